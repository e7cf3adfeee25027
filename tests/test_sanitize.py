"""nbval's output sanitizer masks wall-clock timings only, never a physical quantity in seconds."""

import configparser
import re
from pathlib import Path

CFG = Path(__file__).resolve().parents[1] / "notebooks" / "sanitize.cfg"


def _sanitize(text: str) -> str:
    parser = configparser.ConfigParser()
    parser.read(CFG)
    for section in parser.sections():
        text = re.sub(parser[section]["regex"], parser[section]["replace"], text)
    return text


def test_navigation_times_and_time_steps_are_checked():
    for text in (
        "nav. time 12.92 s",
        "+Network shortens navigation time (s): paper 0.693 s",
        "outcome: collision at 3.75 s",
        "time_limit=25 s dt=0.25 s",
    ):
        assert _sanitize(text) == text


def test_wall_clock_timings_are_masked():
    assert _sanitize("200 updates each, wall 3.4 s") == "200 updates each, TIME"
    assert _sanitize("latency: 0.85 ms per decision") == "TIME per decision"
    assert _sanitize("at 0x7f3a2c") == "at ADDR"

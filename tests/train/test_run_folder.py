"""The run folder's CSV logs: the last complete row, truncation on resume."""

from __future__ import annotations

from mibe_lab.train.run_folder import last_complete_row, truncate_log

HEADER = "episode,env_steps,updates,outcome,time,return,loss,epsilon,wall_s\n"
ROWS = "1,40,0,timeout,25.0,-0.1,0.0,0.5,3.0\n2,90,4,success,11.0,0.4,0.01,0.5,7.5\n"


def test_last_complete_row_skips_a_half_written_line(tmp_path):
    log = tmp_path / "train_log.csv"
    log.write_text(HEADER + ROWS + "3,130,")
    assert last_complete_row(log) == {
        "episode": "2",
        "env_steps": "90",
        "updates": "4",
        "outcome": "success",
        "time": "11.0",
        "return": "0.4",
        "loss": "0.01",
        "epsilon": "0.5",
        "wall_s": "7.5",
    }


def test_last_complete_row_is_none_without_a_complete_row(tmp_path):
    log = tmp_path / "train_log.csv"
    assert last_complete_row(log) is None  # no file
    log.write_text(HEADER)
    assert last_complete_row(log) is None  # header only
    log.write_text(HEADER + "1,40,0,timeout,25.0,,0.0,0.5,3.0\n")  # an empty field
    assert last_complete_row(log) is None


def test_truncate_log_keeps_the_rows_up_to_the_checkpoint(tmp_path):
    log = tmp_path / "train_log.csv"
    log.write_text(HEADER + ROWS)
    truncate_log(log, 1)
    assert log.read_text().splitlines() == [HEADER.strip(), ROWS.splitlines()[0]]

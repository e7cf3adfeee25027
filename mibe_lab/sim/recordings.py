"""Recorded pedestrians (ETH and UCY): per-pedestrian tracks on the simulator's time step.

``read_recording(path)`` reads a ``frame_id pedestrian_id x y`` file (``data/real_crowds/eth_ucy/``)
into one ``Track`` per pedestrian, with time in seconds from the file's own time base
(``SECONDS_PER_FRAME_ID``: 10 frame ids are 0.4 s, except ``biwi_eth``, whose rows resample a
15 fps annotation, so 10 of its ids are 0.667 s). ``resample(track, dt)`` interpolates a track
linearly onto the multiples of ``dt`` it spans; its velocities are the forward differences of those
positions, so ``p[k + 1] = p[k] + v[k] dt`` holds exactly (the last velocity repeats the one before).
A track with a hole longer than ``max_gap`` seconds is split there: nobody is invented to walk across
it. ``scene_tracks(scene)`` joins the files of one of ``SCENES`` (``univ`` is students001 and
students003, the leave-one-out protocol's five scenes plus the two optional ones).

Malformed input is refused with the file, line and column that are wrong.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mibe_lab import settings

SECONDS_PER_FRAME_ID = {
    "biwi_eth": 0.0667,
    "biwi_hotel": 0.04,
    "crowds_zara01": 0.04,
    "crowds_zara02": 0.04,
    "crowds_zara03": 0.04,
    "students001": 0.04,
    "students003": 0.04,
    "uni_examples": 0.04,
}
"""Seconds per frame id of each recording (file stem)."""
SCENES = {
    "eth": ("biwi_eth",),
    "hotel": ("biwi_hotel",),
    "univ": ("students001", "students003"),
    "zara1": ("crowds_zara01",),
    "zara2": ("crowds_zara02",),
    "zara3": ("crowds_zara03",),
    "uni_examples": ("uni_examples",),
}
"""Real-crowd scenes by name: the recordings each one replays (one after the other)."""
MAX_GAP = 1.2
"""Seconds of a missing stretch within a track that interpolation bridges (3 annotated steps)."""


@dataclass(frozen=True)
class Track:
    """One pedestrian: annotated times (s, increasing) and positions (m)."""

    pedestrian: int
    times: np.ndarray
    """``(K,)`` seconds."""
    positions: np.ndarray
    """``(K, 2)`` metres."""


def recordings_dir() -> Path:
    """Where the recordings ship: ``<data>/real_crowds/eth_ucy``."""
    return settings.DATA_DIR / "real_crowds" / "eth_ucy"


def _parse(path: Path) -> np.ndarray:
    rows = []
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.split()
        if len(fields) != 4:
            raise ValueError(
                f"{path}:{n}: {len(fields)} columns ({line.strip()!r}); "
                "expected 4: frame_id pedestrian_id x y"
            )
        values = []
        for col, (name, text) in enumerate(
            zip(("frame_id", "pedestrian_id", "x", "y"), fields, strict=True), 1
        ):
            try:
                value = float(text)
            except ValueError:
                raise ValueError(f"{path}:{n}: column {col} ({name}) is {text!r}, not a number") from None
            if not np.isfinite(value):
                raise ValueError(f"{path}:{n}: column {col} ({name}) is {text!r}; must be finite")
            if col <= 2 and (value < 0 or value != int(value)):
                raise ValueError(
                    f"{path}:{n}: column {col} ({name}) is {text!r}; must be a whole number >= 0"
                )
            values.append(value)
        rows.append(values)
    if not rows:
        raise ValueError(f"{path}: no rows")
    return np.array(rows)


def read_recording(path: str | Path, seconds_per_frame_id: float | None = None) -> dict[int, Track]:
    """Every pedestrian of one recording, by id (time base: ``SECONDS_PER_FRAME_ID`` of its stem).

    Raises:
        FileNotFoundError: no such file.
        ValueError: a malformed line (file, line and column), a pedestrian seen twice in one frame, or
            a file whose time base is unknown and not given.
    """
    path = Path(path)
    if seconds_per_frame_id is None:
        if path.stem not in SECONDS_PER_FRAME_ID:
            raise ValueError(
                f"{path.name}: unknown time base; pass seconds_per_frame_id (known files: "
                f"{', '.join(SECONDS_PER_FRAME_ID)})"
            )
        seconds_per_frame_id = SECONDS_PER_FRAME_ID[path.stem]
    if not seconds_per_frame_id > 0:
        raise ValueError(f"seconds_per_frame_id={seconds_per_frame_id!r}; must be > 0")
    data = _parse(path)
    tracks = {}
    for pid in np.unique(data[:, 1]).astype(int):
        rows = data[data[:, 1] == pid]
        rows = rows[np.argsort(rows[:, 0], kind="stable")]
        if (np.diff(rows[:, 0]) == 0).any():
            frame = int(rows[np.flatnonzero(np.diff(rows[:, 0]) == 0)[0], 0])
            raise ValueError(f"{path}: pedestrian {pid} appears twice in frame {frame}")
        tracks[int(pid)] = Track(int(pid), rows[:, 0] * seconds_per_frame_id, rows[:, 2:4].copy())
    return tracks


def write_recording(tracks: dict[int, Track], path: str | Path, seconds_per_frame_id: float) -> None:
    """Write ``tracks`` in the recordings' format (frame id = time / ``seconds_per_frame_id``)."""
    rows = []
    for track in tracks.values():
        for t, (x, y) in zip(track.times, track.positions, strict=True):
            rows.append((round(float(t) / seconds_per_frame_id), track.pedestrian, float(x), float(y)))
    rows.sort()
    Path(path).write_text("".join(f"{f}\t{p}\t{x!r}\t{y!r}\n" for f, p, x, y in rows))


def resample(
    track: Track, dt: float, max_gap: float = MAX_GAP
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``track`` on the multiples of ``dt``: ``(times (S,), positions (S, 2), velocities (S, 2))`` pieces.

    Linear interpolation between annotations; a hole longer than ``max_gap`` seconds splits the
    track into pieces. A piece too short to hold two multiples of ``dt`` is dropped.

    Raises:
        ValueError: ``dt`` or ``max_gap`` not positive.
    """
    if not dt > 0:
        raise ValueError(f"dt={dt!r}; must be > 0")
    if not max_gap > 0:
        raise ValueError(f"max_gap={max_gap!r}; must be > 0")
    cuts = np.flatnonzero(np.diff(track.times) > max_gap + 1e-9) + 1
    pieces = []
    for times, positions in zip(np.split(track.times, cuts), np.split(track.positions, cuts), strict=True):
        grid = np.arange(np.ceil(times[0] / dt - 1e-9), np.floor(times[-1] / dt + 1e-9) + 1) * dt
        if len(grid) < 2:
            continue
        p = np.stack([np.interp(grid, times, positions[:, i]) for i in (0, 1)], -1)
        v = np.diff(p, axis=0) / dt
        pieces.append((grid, p, np.concatenate([v, v[-1:]])))
    return pieces


def scene_tracks(scene: str, folder: Path | None = None) -> dict[tuple[str, int], Track]:
    """Every track of a real-crowd scene, keyed ``(recording, pedestrian id)``.

    Raises:
        ValueError: an unknown scene (the allowed ones are named).
    """
    if scene not in SCENES:
        raise ValueError(f"scene={scene!r}; allowed: {', '.join(SCENES)}")
    folder = Path(folder or recordings_dir())
    out = {}
    for stem in SCENES[scene]:
        for pid, track in read_recording(folder / f"{stem}.txt").items():
            out[(stem, pid)] = track
    return out


def walking_speeds(tracks: dict, dt: float = 0.25) -> np.ndarray:
    """The speed of every resampled step of ``tracks`` (m/s)."""
    speeds = [np.hypot(*v[:-1].T) for t in tracks.values() for _, _, v in resample(t, dt)]
    return np.concatenate(speeds) if speeds else np.zeros(0)


def main(argv: list[str] | None = None) -> int:
    """``python -m mibe_lab.sim.recordings``: what each shipped recording holds."""
    argparse.ArgumentParser(description=main.__doc__).parse_args(argv)
    print(
        f"{'recording':14s} {'rows':>6s} {'frames':>6s} {'people':>6s} {'per frame':>9s} {'median m/s':>10s}"
    )
    for stem in SECONDS_PER_FRAME_ID:
        path = recordings_dir() / f"{stem}.txt"
        data = _parse(path)
        frames = np.unique(data[:, 0])
        speed = np.median(walking_speeds(read_recording(path)))
        print(
            f"{stem:14s} {len(data):6d} {len(frames):6d} {len(np.unique(data[:, 1])):6d} "
            f"{len(data) / len(frames):9.1f} {speed:10.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

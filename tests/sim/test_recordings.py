"""The recorded-crowd loader: time base, gaps, interpolation, velocities, errors."""

import numpy as np
import pytest

from mibe_lab.sim.recordings import (
    SCENES,
    SECONDS_PER_FRAME_ID,
    read_recording,
    recordings_dir,
    resample,
    scene_tracks,
    walking_speeds,
    write_recording,
)

# pedestrian 1 walks +1 m per annotated frame (0.4 s) along x, with frames 30 and 40 missing (a
# 1.2 s hole, which is bridged); pedestrian 2 is seen at frames 0-10, then again at 70-90 (a 2.4 s
# hole, which splits it); the rows are out of order, as the files' row order means nothing
HAND = """10\t1\t1.0\t0.0
0\t1\t0.0\t0.0
20\t1\t2.0\t0.0
50\t1\t5.0\t0.0
0\t2\t0.0\t5.0
10\t2\t0.0\t5.4
70\t2\t0.0\t7.8
90\t2\t0.0\t8.2
"""


def test_a_hand_built_file_with_gaps(tmp_path):
    path = tmp_path / "hand.txt"
    path.write_text(HAND)
    tracks = read_recording(path, seconds_per_frame_id=0.04)
    assert sorted(tracks) == [1, 2]
    one = tracks[1]
    np.testing.assert_allclose(one.times, [0.0, 0.4, 0.8, 2.0])
    [(t, p, v)] = resample(one, 0.25)
    np.testing.assert_allclose(t, np.arange(9) * 0.25)  # 0 .. 2.0 s
    np.testing.assert_allclose(p[:, 0], t / 0.4)  # 2.5 m/s throughout, across the hole too
    np.testing.assert_allclose(v[:, 0], 2.5)
    np.testing.assert_allclose(p[1:], p[:-1] + v[:-1] * 0.25)  # velocities agree with positions
    pieces = resample(tracks[2], 0.25)
    assert [len(piece[0]) for piece in pieces] == [2, 3]  # 0-0.4 s and 2.8-3.6 s on the 0.25 s grid
    np.testing.assert_allclose(pieces[1][0], [3.0, 3.25, 3.5])
    np.testing.assert_allclose(pieces[1][1][:, 1], [7.9, 8.025, 8.15])  # 0.5 m/s from 7.8 m at 2.8 s


def test_round_trip(tmp_path):
    path = tmp_path / "hand.txt"
    path.write_text(HAND)
    tracks = read_recording(path, seconds_per_frame_id=0.04)
    again = tmp_path / "again.txt"
    write_recording(tracks, again, 0.04)
    back = read_recording(again, seconds_per_frame_id=0.04)
    for pid, track in tracks.items():
        np.testing.assert_allclose(back[pid].times, track.times)
        np.testing.assert_array_equal(back[pid].positions, track.positions)
    # resampled at its own annotation step, a track gives back its annotated points
    [(t, p, _)] = resample(tracks[1], 0.4, max_gap=2.0)
    np.testing.assert_allclose(p[[0, 1, 2, 5]], tracks[1].positions)


def test_every_scene_walks_at_a_human_speed():
    """The time base: read at 0.4 s per 10 ids, ETH would walk at about 2.5 m/s."""
    for scene in SCENES:
        median = float(np.median(walking_speeds(scene_tracks(scene))))
        assert 0.5 <= median <= 1.6, (scene, median)
    eth = recordings_dir() / "biwi_eth.txt"
    wrong = float(np.median(walking_speeds(read_recording(eth, seconds_per_frame_id=0.04))))
    assert wrong > 2.0
    assert set(SECONDS_PER_FRAME_ID) == {s for stems in SCENES.values() for s in stems}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("0\t1\t0.0\n", r"bad.txt:1: 3 columns"),
        ("0\t1\t0.0\t0.0\n10\t1\tx\t0.0\n", r"bad.txt:2: column 3 \(x\) is 'x', not a number"),
        ("0\t1.5\t0.0\t0.0\n", r"bad.txt:1: column 2 \(pedestrian_id\) is '1.5'; must be a whole number"),
        ("0\t1\tnan\t0.0\n", r"bad.txt:1: column 3 \(x\) is 'nan'; must be finite"),
        ("0\t1\t0.0\t0.0\n0\t1\t1.0\t0.0\n", r"pedestrian 1 appears twice in frame 0"),
        ("\n", r"bad.txt: no rows"),
    ],
)
def test_malformed_files_name_file_line_and_column(tmp_path, text, message):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_recording(path, seconds_per_frame_id=0.04)


def test_bad_arguments():
    with pytest.raises(ValueError, match="scene='mall'; allowed: eth, hotel, univ"):
        scene_tracks("mall")
    with pytest.raises(ValueError, match="unknown time base"):
        read_recording(recordings_dir() / "nowhere.txt")
    track = next(iter(scene_tracks("hotel").values()))
    with pytest.raises(ValueError, match="dt=0"):
        resample(track, 0)

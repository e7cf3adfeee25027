"""The attention over an episode is the policy's own window, and the failure gallery picks in order."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
from matplotlib import pyplot as plt  # noqa: E402

from mibe_lab.config import GENERAL_DENSE  # noqa: E402
from mibe_lab.nets import make_network  # noqa: E402
from mibe_lab.nets.base import featurize  # noqa: E402
from mibe_lab.results.gallery import first_failures  # noqa: E402
from mibe_lab.rollout import reference_scene  # noqa: E402
from mibe_lab.viz.learned_plot import episode_attention, plot_episode_attention, plot_speed_profiles  # noqa: E402


def test_episode_attention_is_each_state_s_window():
    torch.manual_seed(0)
    net = make_network("mibe").eval()
    scenes = [reference_scene(GENERAL_DENSE, steps=k) for k in range(6)]
    robot = np.stack([s.robot[0] for s in scenes])
    humans = np.stack([s.humans[0] for s in scenes])
    weights = episode_attention(net, robot, humans, window=4)
    assert weights.shape == (6, 2, 5) and np.allclose(weights.sum(-1) <= 1 + 1e-6, True)
    for t, index in ((0, [0, 0, 0, 0]), (5, [2, 3, 4, 5])):  # padded with the first state at the start
        f = featurize(robot[index], humans[index])
        with torch.no_grad():
            chi = net.attention(f.robot[None], f.humans[None])[0, -1, :, 0, 1:].numpy()
        np.testing.assert_allclose(weights[t], chi, atol=1e-6)
    with pytest.raises(ValueError, match="window=0"):
        episode_attention(net, robot, humans, window=0)
    fig, (a, b) = plt.subplots(2)
    plot_episode_attention(a, weights, 0.25)
    plot_speed_profiles(b, {"reference": robot})
    plt.close(fig)


def test_first_failures_takes_each_row_s_first_unsolved_crowd(tmp_path):
    rows = "method,seed,outcome,time,min_separation,unsafe_steps\n"
    rows += "a,1,success,9.0,0.5,0\na,2,timeout,25.0,0.5,0\na,3,collision,3.0,-0.1,2\n"
    rows += "b,1,success,9.0,0.5,0\nb,2,success,9.0,0.5,0\n"
    (tmp_path / "episodes_general_dense.csv").write_text(rows)
    assert first_failures("general_dense", ["a", "b", "c"], tmp_path) == {"a": (1, "timeout")}

import dataclasses

import numpy as np
import pytest

from mibe_lab.config import CROWDNAV_CLASSIC, DENSE, GENERAL_DENSE, EnvConfig, scenario_config
from mibe_lab.sim.scenarios import (
    PlacementError,
    sample_humans,
    sample_humans_reference,
    sample_new_goal,
)


@pytest.mark.parametrize("config", [GENERAL_DENSE, DENSE, CROWDNAV_CLASSIC])
def test_placement_rules(config):
    for seed in range(50):
        starts, goals = sample_humans(config, np.random.default_rng(seed))
        n = config.num_humans
        assert starts.shape == goals.shape == (n, 2)
        pts = np.concatenate([[config.robot_start], starts])
        gls = np.concatenate([[config.robot_goal], goals])
        min_gap = 2 * 0.3 + 0.2
        for i in range(1, n + 1):
            for j in range(i):
                assert np.hypot(*(pts[i] - pts[j])) >= min_gap - 1e-12
                assert np.hypot(*(gls[i] - gls[j])) >= min_gap - 1e-12
        circle = starts[: config.num_circle_humans]
        # on the 4 m circle within +-0.5 m noise per coordinate; goal is the antipode
        assert np.all(np.abs(np.hypot(*circle.T) - 4.0) <= 0.5 * np.sqrt(2) + 1e-9)
        np.testing.assert_allclose(goals[: config.num_circle_humans], -circle)
        square_s = starts[config.num_circle_humans :]
        square_g = goals[config.num_circle_humans :]
        assert np.all(np.abs(square_s) <= 5) and np.all(np.abs(square_g) <= 5)
        assert np.all(np.sign(square_s[:, 0]) != np.sign(square_g[:, 0]))


def test_same_seed_same_crowd():
    a = sample_humans(DENSE, np.random.default_rng(7))
    b = sample_humans(DENSE, np.random.default_rng(7))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_impossible_crowd_gives_up_with_clear_error():
    config = dataclasses.replace(GENERAL_DENSE, num_circle_humans=40, placement_max_tries=50)
    with pytest.raises(PlacementError, match="could not place human"):
        sample_humans(config, np.random.default_rng(0))
    with pytest.raises(PlacementError, match="could not place human"):
        sample_humans_reference(config, np.random.default_rng(0))


@pytest.mark.parametrize(
    "config",
    [
        GENERAL_DENSE,
        DENSE,
        CROWDNAV_CLASSIC,
        dataclasses.replace(
            DENSE, num_square_humans=8, num_circle_humans=6, human_radius=0.45, placement_max_tries=400
        ),
    ],
)
def test_compiled_placement_is_the_reference_bit_for_bit(config):
    """Same crowds and the same generator state after (goal re-sampling draws on from there)."""
    seeds = [*range(300), *range(1_000_000, 1_000_100), *range(2_000_000, 2_000_100)]
    for seed in seeds:
        fast, slow = np.random.default_rng(seed), np.random.default_rng(seed)
        try:
            got = sample_humans(config, fast)
        except PlacementError as error:
            with pytest.raises(PlacementError, match=str(error).split(" of ")[0]):
                sample_humans_reference(config, slow)
            continue
        want = sample_humans_reference(config, slow)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
        assert fast.random() == slow.random()


def test_new_goal_in_square_and_away():
    rng = np.random.default_rng(0)
    for _ in range(200):
        pos = rng.uniform(-5, 5, 2)
        goal = sample_new_goal(GENERAL_DENSE, pos, rng)
        assert np.all(np.abs(goal) <= 5)
        assert np.hypot(*(goal - pos)) >= 0.8


@pytest.mark.parametrize(
    "field,value",
    [
        ("human_radius", -0.1),
        ("v_pref", 0.0),
        ("num_circle_humans", -1),
        ("time_step", 0.0),
        ("scenario", "mall"),
        ("kinematics", "car"),
    ],
)
def test_invalid_config_names_value(field, value):
    with pytest.raises(ValueError, match=field.split("_")[0]):
        EnvConfig(**{field: value})


def test_unknown_scenario():
    with pytest.raises(ValueError, match="unknown scenario 'mall'"):
        scenario_config("mall")

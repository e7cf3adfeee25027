import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mibe_lab.config import DENSE, GENERAL_DENSE, RewardConfig
from mibe_lab.env import CrowdNavEnv, CrowdNavVectorEnv


@pytest.mark.filterwarnings("ignore:.*infinity")
def test_check_env_passes():
    check_env(CrowdNavEnv(GENERAL_DENSE), skip_render_check=True)


def test_single_env_seeded_and_terminates():
    env = CrowdNavEnv(DENSE, RewardConfig(kind="crowdnav"))
    obs_a, _ = env.reset(seed=3)
    obs_b, _ = env.reset(seed=3)
    np.testing.assert_array_equal(obs_a["humans"], obs_b["humans"])
    assert obs_a["humans"].shape == (10, 5) and obs_a["robot"].shape == (9,)
    total, done, steps = 0.0, False, 0
    while not done:
        obs, r, term, trunc, info = env.step(1 + 4 * 16 + 4)  # full speed towards the goal
        total += r
        steps += 1
        done = term or trunc
    assert steps <= DENSE.max_steps
    assert info["success"] or info["collision"] or info["timeout"]
    if info["success"]:
        assert r == pytest.approx(1.0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


def test_bad_action():
    env = CrowdNavEnv(GENERAL_DENSE)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action=81"):
        env.step(81)


def test_vector_env_next_step_autoreset():
    venv = CrowdNavVectorEnv(4, GENERAL_DENSE)
    obs, info = venv.reset(seed=0)
    assert obs["robot"].shape == (4, 9) and obs["humans"].shape == (4, 5, 5)
    assert venv.observation_space.contains(obs)
    ended_once = False
    prev_done = np.zeros(4, dtype=bool)
    for _ in range(200):
        obs, rew, term, trunc, info = venv.step(np.full(4, 1 + 4 * 16 + 4))
        if ended_once:
            # the step after an end returns the new episode's start with reward 0
            np.testing.assert_allclose(obs["robot"][prev_done, :2], [[0.0, -4.0]] * prev_done.sum())
            assert (rew[prev_done] == 0).all() and not term[prev_done].any()
            break
        if (term | trunc).any():
            prev_done = term | trunc
            ended_once = True
    assert ended_once


def test_vector_env_reproducible():
    a = CrowdNavVectorEnv(3, DENSE)
    b = CrowdNavVectorEnv(3, DENSE)
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    np.testing.assert_array_equal(oa["humans"], ob["humans"])


def test_vector_env_bad_input():
    with pytest.raises(ValueError, match="num_envs"):
        CrowdNavVectorEnv(0)
    venv = CrowdNavVectorEnv(2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="expected \\(2,\\)"):
        venv.step(np.zeros(3, dtype=int))


@pytest.mark.parametrize("config", [GENERAL_DENSE, DENSE])
def test_the_single_env_steps_as_the_vector_env_does(config):
    """Regression for the batch-1 fast path: same states, rewards and infos as one vector slot."""
    single = CrowdNavEnv(config)
    vector = CrowdNavVectorEnv(1, config)
    _, info = single.reset(seed=3)
    vector.sim.reset([info["episode_seed"]])
    rng = np.random.default_rng(0)
    for _ in range(60):
        action = int(rng.integers(81))
        obs, reward, terminated, truncated, info = single.step(action)
        v_obs, v_reward, v_terminated, v_truncated, v_info = vector.step(np.array([action]))
        np.testing.assert_array_equal(obs["robot"], v_obs["robot"][0])
        np.testing.assert_array_equal(obs["humans"], v_obs["humans"][0])
        assert reward == v_reward[0] and type(reward) is float
        assert (terminated, truncated) == (bool(v_terminated[0]), bool(v_truncated[0]))
        assert info == {k: v[0].item() for k, v in v_info.items()}
        if terminated or truncated:
            break

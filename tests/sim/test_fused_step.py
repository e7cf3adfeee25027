"""The compiled step must equal the readable reference functions it replaces."""

import numpy as np
import pytest

from mibe_lab.config import DENSE, GENERAL_DENSE
from mibe_lab.sim.crowd import CrowdSim, preferred_velocity
from mibe_lab.sim.events import step_events
from mibe_lab.sim.orca import orca_velocities


@pytest.mark.parametrize("config", [GENERAL_DENSE, DENSE])
def test_step_matches_reference_pipeline(config):
    rng = np.random.default_rng(0)
    sim = CrowdSim(config, 64)
    sim.reset(np.arange(64))
    for _ in range(40):
        velocity = rng.uniform(-1, 1, (64, 2))
        robot, humans, goals, done = (
            sim.robot.copy(),
            sim.humans.copy(),
            sim.human_goals.copy(),
            sim.done.copy(),
        )
        pref = preferred_velocity(humans[..., :2], goals, config.v_pref)
        radii = np.full(humans.shape[:2], config.human_radius + config.orca_radius_padding)
        new_v = orca_velocities(
            humans[..., :2],
            humans[..., 2:4],
            pref,
            radii,
            np.full(humans.shape[:2], config.v_pref),
            dt=config.time_step,
        )
        next_humans = humans.copy()
        next_humans[..., 2:4] = new_v
        next_humans[..., :2] += new_v * config.time_step
        next_robot = robot.copy()
        next_robot[:, 2:4] = velocity
        next_robot[:, :2] += velocity * config.time_step
        ref = step_events(robot, humans, next_robot, next_humans, timed_out=sim.steps + 1 >= config.max_steps)
        events = sim.step(velocity)
        live = ~done
        np.testing.assert_array_equal(sim.humans[live][..., :4], next_humans[live][..., :4])
        np.testing.assert_array_equal(sim.robot[live][:, :4], next_robot[live][:, :4])
        np.testing.assert_allclose(events.separation[live], ref.separation[live], atol=1e-12)
        for name in ("collision", "success", "timeout", "discomfort"):
            np.testing.assert_array_equal(getattr(events, name)[live], getattr(ref, name)[live])
            assert not getattr(events, name)[done].any()
        np.testing.assert_array_equal(sim.humans[done], humans[done])  # finished ones frozen


def test_a_cache_compiled_against_another_orca_is_dropped(tmp_path):
    from mibe_lab.sim import fused_step

    stale = tmp_path / "fused_step.advance-26.py311.1.nbc"
    index = tmp_path / "fused_step.advance-26.py311.nbi"
    other = tmp_path / "orca._lp1-48.py311.nbi"
    for path in (stale, index, other):
        path.write_text("compiled")
    (tmp_path / "fused_step.orca-stamp").write_text("an older orca.py")
    fused_step._drop_stale_cache({tmp_path})
    assert not stale.exists() and not index.exists() and other.exists()
    # the stamp now matches: a fresh cache is kept
    stale.write_text("compiled")
    fused_step._drop_stale_cache({tmp_path})
    assert stale.exists()

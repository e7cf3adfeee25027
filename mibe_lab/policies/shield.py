"""A safety shield for any policy: veto the actions whose short sweep meets a predicted human.

The paper's stated limitation is that its robot "still has a probability of collision"; every learned
method here collides too. ``Shielded`` wraps any policy and checks, at every step, the velocity the
policy chose against a prediction of the crowd over ``T = horizon_steps * dt``:

1. **Candidates** ``k = 0 .. 81``: the policy's own velocity (k = 0), then the policy's 81 actions
   (k = a + 1), ranked by the policy itself: value-lookahead policies by ``r + gamma_bar V(s')``
   (``lookahead_values``, world-frame action indices), Q policies by the planner's Q
   (``last_plan.q``, robot-centric indices), ORCA and any other policy by nearness to its velocity.
2. **Prediction**: humans walk at constant velocity, or by a learned state predictor one step at a
   time; the robot holds the candidate velocity for the whole horizon (its sweep).
3. **Clearance** ``c_ki``: the smallest surface-to-surface distance between robot and human ``i``
   over the horizon, by the simulator's closest approach of linear motions on each predicted step.
4. **Tests**: candidate ``k`` passes at distance ``m`` if ``c_ki >= min(m, c_i(0))`` for every human,
   where ``c_i(0)`` is the distance now: a robot already closer than ``m`` may hold or open the gap,
   never close it. First ``m = d_safe + margin`` (discomfort), then ``m = margin`` (contact).
5. **Choice**: the best-ranked candidate passing the first test, else the second, else the
   fallback (``ShieldConfig.fallback``): ``widest``, the candidate with the largest ``min_i c_ki``
   (ties to the better ranked); ``latest``, the candidate whose predicted contact comes latest
   (the most steps of the horizon passing the contact test, ``clear_steps``), ties to the widest,
   then the better ranked.

The ranking is only needed where the policy's own velocity fails the first test, so a value policy
pays its second lookahead there alone. Nothing is trained; the shield adds no memory of its own.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from mibe_lab.config import EnvConfig, ShieldConfig
from mibe_lab.policies.base import Policy, decision_margins
from mibe_lab.policies.learned import QPlanningPolicy, ValueLookaheadPolicy
from mibe_lab.policies.shield_rule import (
    TIERS,
    TOLERANCE,
    choice_margin,
    choose,
    clear_steps,
    latest_choice,
    predict_humans,
    sweep_clearance,
)
from mibe_lab.sim.actions import NUM_ACTIONS, velocities
from mibe_lab.state import check_state


class Shielded:
    """Any policy behind the safety shield (batched like every policy; no training).

    Args:
        policy: the wrapped policy (``OrcaPolicy``, ``ValueLookaheadPolicy``, ``QPlanningPolicy`` or
            any other ``Policy``; those without a ranking are ranked by nearness to their velocity).
        env_config: the scene (time step, discomfort distance, kinematics of value policies).
        config: horizon, margin and prediction (default ``ShieldConfig()``).
        predictor: state predictor for ``prediction="learned"`` (default: the wrapped Q policy's).

    After ``act``: ``last_choice`` ``(B,)`` (0 = the policy's own velocity kept, ``a + 1`` = its
    action ``a``; -1 for rows not live), ``last_tier`` ``(B,)`` (1..3, see ``TIERS``; 0 not live),
    ``last_clearance`` ``(B, 82)`` (``min_i c_ki``, m). ``stats`` counts decisions and overrides.
    """

    def __init__(
        self,
        policy: Policy,
        env_config: EnvConfig,
        config: ShieldConfig | None = None,
        *,
        predictor: Any = None,
    ) -> None:
        config = config or ShieldConfig()
        self.policy, self.env_config, self.config = policy, env_config, config
        self.name = f"shielded_{policy.name}"
        if config.prediction == "learned" and predictor is None:
            predictor = policy.predictor if isinstance(policy, QPlanningPolicy) else None
            if predictor is None:
                raise ValueError(
                    f"shield prediction='learned' needs a predictor: pass predictor= or "
                    f"wrap a QPlanningPolicy (got {type(policy).__name__})"
                )
        self.predictor = predictor if config.prediction == "learned" else None
        self.last_choice = np.zeros(0, dtype=np.int64)
        self.last_tier = np.zeros(0, dtype=np.int64)
        self.last_clearance = np.zeros((0, NUM_ACTIONS + 1))
        self.last_seconds = 0.0
        """Seconds the last ``act`` spent in the shield itself (the wrapped policy's call excluded)."""
        self.last_margin = np.zeros(0)
        """``(B,)`` the nearest tie of the last step: the wrapped policy's own choice, or the
        shield's among its candidates (``choice_margin``), whichever is nearer; NaN not live."""
        self.reset_stats()

    def reset(self, batch_size: int, indices: np.ndarray | None = None) -> None:
        """Reset the wrapped policy's memory (the shield keeps none; ``stats`` run on)."""
        self.policy.reset(batch_size, indices)

    def reset_stats(self) -> None:
        """Zero the counters of ``stats``."""
        self._calls, self._seconds = 0, 0.0
        self._decisions, self._overrides = 0, 0
        self._tiers = np.zeros(len(TIERS) + 1, dtype=np.int64)

    def stats(self) -> dict[str, Any]:
        """Decisions, overrides (the shield changed the policy's velocity) and the shield's own time.

        Returns:
            ``decisions``, ``overrides``, ``override_fraction``, a count per ``TIERS`` entry,
            ``calls`` (``act`` calls) and ``ms_per_call`` (time spent in the shield, wrapped
            policy excluded, per call).
        """
        d = self._decisions
        out: dict[str, Any] = {
            "decisions": d,
            "overrides": self._overrides,
            "override_fraction": self._overrides / d if d else float("nan"),
        }
        out.update({name: int(self._tiers[t]) for t, name in enumerate(TIERS, 1)})
        out.update(
            calls=self._calls, ms_per_call=1e3 * self._seconds / self._calls if self._calls else float("nan")
        )
        return out

    def act(
        self,
        robot: np.ndarray,
        humans: np.ndarray,
        live: np.ndarray | None = None,
        mask: np.ndarray | None = None,
    ) -> np.ndarray:
        """The wrapped policy's velocities ``(B, 2)`` where they pass, the shield's choice elsewhere.

        Every velocity returned is at most v_pref fast (the policy's own is capped there: float32
        ORCA may overshoot it by ~1e-8 m/s). ``mask`` ``(B, N)`` marks the humans present (None:
        all); the others constrain nothing.
        """
        if mask is None:
            velocity = np.asarray(self.policy.act(robot, humans, live=live), dtype=float)
        else:
            mask = np.asarray(mask, dtype=bool)
            if mask.shape != humans.shape[:2]:
                want = humans.shape[:2]
                raise ValueError(f"mask has shape {mask.shape}; expected {want} (B, N) like humans")
            velocity = np.asarray(self.policy.act(robot, humans, live=live, mask=mask), dtype=float)
        start = time.perf_counter()
        check_state(robot, humans)
        b = len(robot)
        idx = np.arange(b) if live is None else np.nonzero(live)[0]
        self.last_choice, self.last_tier = np.full(b, -1), np.zeros(b, dtype=np.int64)
        self.last_clearance = np.full((b, NUM_ACTIONS + 1), np.nan)
        self.last_margin = np.full(b, np.nan)
        own_margin = decision_margins(self.policy, b)
        if len(idx):
            out = velocity.copy()
            rows = None if mask is None else mask[idx]
            out[idx] = self._shield(robot[idx], humans[idx], velocity[idx], idx, own_margin[idx], rows)
            velocity = out
        self.last_seconds = time.perf_counter() - start
        self._calls += 1
        self._seconds += self.last_seconds
        return velocity

    def _shield(
        self,
        robot: np.ndarray,
        humans: np.ndarray,
        own: np.ndarray,
        idx: np.ndarray,
        own_margin: np.ndarray,
        mask: np.ndarray | None,
    ) -> np.ndarray:
        c, e = self.config, self.env_config
        speed, v_pref = np.sqrt((own**2).sum(-1, keepdims=True)), robot[:, 7:8]
        own = np.where(speed > v_pref + TOLERANCE, own * v_pref / np.maximum(speed, 1e-12), own)
        candidates = np.concatenate([own[:, None], self._action_velocities(robot)], 1)  # (L, 82, 2)
        knots = predict_humans(humans, c.horizon_steps, e.time_step, self.predictor, mask)
        clearance = sweep_clearance(robot, candidates, knots, humans[..., 4], c.horizon_steps * e.time_step)
        current = (
            np.sqrt(((humans[..., :2] - robot[:, None, :2]) ** 2).sum(-1))
            - humans[..., 4]
            - robot[:, None, 4]
        )
        if mask is not None:  # a human not present constrains nothing
            clearance = np.where(mask[:, None, :], clearance, np.inf)
            current = np.where(mask, current, np.inf)
        distances = (e.d_safe + c.margin, c.margin)
        ranking = np.full(candidates.shape[:2], -np.inf)
        ranking[:, 0] = np.inf
        first = (clearance[:, 0] >= np.minimum(distances[0], current) - TOLERANCE).all(-1)
        first &= np.isfinite(own).all(-1)
        need = np.nonzero(~first)[0]
        if len(need):
            ranking[need, 1:] = self._ranking(robot, humans, own, need, mask)
        choice, tier = choose(clearance, current, ranking, distances)
        fallen = np.nonzero(tier == len(distances) + 1)[0]
        if c.fallback == "latest" and len(fallen):
            choice[fallen] = self._latest(
                robot, humans, candidates, current, clearance, ranking, fallen, mask
            )
        self.last_choice[idx], self.last_tier[idx] = choice, tier
        self.last_margin[idx] = np.minimum(
            own_margin, choice_margin(clearance, current, ranking, distances, choice, tier)
        )
        self.last_clearance[idx] = clearance.min(-1) if clearance.shape[-1] else np.inf
        self._decisions += len(idx)
        self._overrides += int((choice != 0).sum())
        self._tiers += np.bincount(tier, minlength=len(TIERS) + 1)
        return candidates[np.arange(len(choice)), choice]

    def _latest(
        self,
        robot: np.ndarray,
        humans: np.ndarray,
        candidates: np.ndarray,
        current: np.ndarray,
        clearance: np.ndarray,
        ranking: np.ndarray,
        rows: np.ndarray,
        mask: np.ndarray | None,
    ) -> np.ndarray:
        """The ``latest`` fallback's choice on ``rows`` (``clear_steps``, ``latest_choice``)."""
        c, dt = self.config, self.env_config.time_step
        h, seen = humans[rows], None if mask is None else mask[rows]
        if self.predictor is None:  # constant velocity at every step of the horizon
            times = dt * np.arange(c.horizon_steps + 1)[None, :, None, None]
            knots = h[:, None, :, :2] + h[:, None, :, 2:4] * times
        else:
            knots = predict_humans(h, c.horizon_steps, dt, self.predictor, seen)
        steps = clear_steps(robot[rows], candidates[rows], h, current[rows], c.margin, dt, knots, seen)
        return latest_choice(clearance[rows], ranking[rows], steps)

    def _action_velocities(self, robot: np.ndarray) -> np.ndarray:
        """``(L, 81, 2)`` world velocities of the wrapped policy's 81 actions, in its own index frame."""
        if isinstance(self.policy, ValueLookaheadPolicy):  # the env's indices at the scene's v_pref
            e = self.env_config
            frame, kinematics, v_pref = "world", e.kinematics, e.v_pref
        else:  # Q networks index from the goal direction; others get world-frame actions
            frame = self.policy.frame if isinstance(self.policy, QPlanningPolicy) else "world"
            kinematics, v_pref = "holonomic", None
        every = np.arange(NUM_ACTIONS)[None]
        return velocities(every, robot[:, None], frame=frame, kinematics=kinematics, v_pref=v_pref)[0]

    def _ranking(
        self,
        robot: np.ndarray,
        humans: np.ndarray,
        own: np.ndarray,
        rows: np.ndarray,
        mask: np.ndarray | None,
    ) -> np.ndarray:
        """``(R, 81)`` the policy's preference over its actions on ``rows`` (larger is better)."""
        if isinstance(self.policy, ValueLookaheadPolicy):
            seen = None if mask is None else mask[rows]
            return self.policy.lookahead_values(robot[rows], humans[rows], seen).cpu().double().numpy()
        if isinstance(self.policy, QPlanningPolicy) and self.policy.last_plan is not None:
            q = self.policy.last_plan.q.detach().cpu().double().numpy()
            if len(q) == len(robot):  # the plan covers the live rows, in order
                return q[rows]
        # no ranking of its own (ORCA and others): the nearer to its velocity, the better
        actions = self._action_velocities(robot[rows])
        return -np.sqrt(((actions - own[rows, None]) ** 2).sum(-1))

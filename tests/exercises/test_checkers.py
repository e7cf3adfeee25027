"""Every notebook checker accepts the worked solution, rejects a typical wrong answer with a hint,
and reports a stub that raises NotImplementedError without crashing."""

import numpy as np
import pytest
import torch

from mibe_lab import exercises
from mibe_lab.exercises import solutions as S
from mibe_lab.exercises.checks import NOT_IMPLEMENTED


def _wald(k, n):  # the interval the Wilson interval replaces
    p = k / n
    half = 1.96 * np.sqrt(p * (1 - p) / n)
    return p - half, p + half


def _gru_swapped(x, h, w_ih, w_hh, b_ih, b_hh):  # z weighs the candidate instead of the memory
    out = S.gru_cell(x, h, w_ih, w_hh, b_ih, b_hh)
    z = 1 / (1 + np.exp(-(np.split(w_ih @ x + b_ih, 3)[1] + np.split(w_hh @ h + b_hh, 3)[1])))
    n = (out - z * h) / (1 - z)
    return z * n + (1 - z) * h


def _attention_unmasked(layer, nodes, mask):
    return S.attention_weights(layer, nodes, torch.ones_like(mask))


CASES = {  # checker: (worked solution, a typical wrong answer)
    "check_wilson_interval": (S.wilson_interval, _wald),
    "check_permitted": (S.permitted, lambda d, p, v: not S.permitted(d, p, v)),
    "check_repulsive_force": (
        S.repulsive_force,
        lambda pr, ph, rs, phi, dh: S.repulsive_force(pr, ph, 0.0, phi, dh),  # centre distance
    ),
    "check_safety_reward": (S.safety_reward, lambda sep, d: -S.safety_reward(sep, d)),
    "check_angular_grid": (S.angular_grid, lambda off, u, r: S.angular_grid(off, u, 1e9)),  # no cap
    "check_gru_cell": (S.gru_cell, _gru_swapped),
    "check_attention_weights": (S.attention_weights, _attention_unmasked),
    "check_dueling_q": (S.dueling_q, lambda v, a: v[:, None] + a),
    "check_eq25_blend": (S.eq25_blend, lambda q, r, v, d, g, t: 0.5 * (q + r + (0 if t else g * v))),
    "check_double_dqn_target": (
        S.double_dqn_target,
        lambda r, qo, qt, t, g: r + g * np.where(t, 0.0, qt.max(-1)),  # plain max of the target net
    ),
    "check_lookahead_action": (S.lookahead_action, lambda r, v, t, g: int(np.argmax(r + g * v))),
    "check_episode_safety": (S.episode_safety, lambda m, d: S.episode_safety(m, d - 1e-3)),  # >= for >
    "check_paired_gain": (S.paired_gain, lambda a, b: (float(np.mean(a)), 0, 0)),  # unpaired, no counts
    "check_slow_share": (S.slow_share, lambda r: float(np.mean(np.hypot(*r[1:, 2:4].T) <= 0.3))),  # <= for <
    "check_kept_episode": (
        S.kept_episode,
        lambda e, s, t: S.kept_episode(e, s, [0.0] * len(t)),  # ignores the time at equal success
    ),
    "check_nearest_in_range": (
        S.nearest_in_range,
        lambda xy, p, k, r: S.nearest_in_range(xy, p, k, np.inf),  # forgets the sensing range
    ),
}


def test_every_exported_checker_is_tested():
    shield = {"check_shield_choice", "check_swept_clearance"}  # tests/policies/test_shield.py, on solutions
    assert set(exercises.__all__) - shield == set(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_checker_accepts_the_solution(name, capsys):
    assert getattr(exercises, name)(CASES[name][0]) is True
    assert "checks passed" in capsys.readouterr().out


@pytest.mark.parametrize("name", sorted(CASES))
def test_checker_rejects_a_wrong_answer_with_a_hint(name, capsys):
    assert getattr(exercises, name)(CASES[name][1]) is False
    out = capsys.readouterr().out
    assert "hint:" in out and "checks passed" not in out


@pytest.mark.parametrize("name", sorted(CASES))
def test_checker_reports_a_stub(name, capsys):
    def stub(*args):
        raise NotImplementedError

    assert getattr(exercises, name)(stub) is False
    assert capsys.readouterr().out.strip() == NOT_IMPLEMENTED


def test_checker_reports_an_error_without_raising(capsys):
    assert exercises.check_wilson_interval(lambda k, n: 1 / 0) is False
    assert "raised ZeroDivisionError" in capsys.readouterr().out

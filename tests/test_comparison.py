import numpy as np
import pytest

from mibe_lab.comparison import _contains, _order_verdict, bootstrap, claims


def test_bootstrap_interval_brackets_the_statistic():
    rng = np.random.default_rng(1)
    a, b = rng.normal(12.0, 1.0, 400), rng.normal(11.0, 1.0, 400)
    lo, hi = bootstrap(lambda x, y: x.mean() - y.mean(), a, b)
    assert lo < a.mean() - b.mean() < hi and 0.7 < lo < hi < 1.3
    assert bootstrap(lambda x, y: x.mean() - y.mean(), a, b) == (lo, hi)  # fixed seed
    assert all(np.isnan(bootstrap(np.mean, np.zeros(0))))


def test_verdict_rules():
    assert _order_verdict(0.1, 0.5) == "holds"
    assert _order_verdict(-0.1, 0.5) == "not resolved"
    assert _order_verdict(-0.5, -0.1) == "does not hold"
    assert _contains((0.96, 0.98), 0.971) == "consistent"
    assert _contains((0.99, 1.0), 0.971) == "differs (ours higher)"
    assert _contains((0.90, 0.95), 0.971) == "differs (ours lower)"


def test_claims_need_the_tables(tmp_path):
    with pytest.raises(FileNotFoundError, match="make reproduce"):
        claims(tmp_path)


def _row(success, lo, hi, time=12.0):
    return {"success_rate": success, "success_rate_ci": (lo, hi), "nav_time": time}


def test_a_ranking_over_part_of_the_methods_is_not_resolved():
    from mibe_lab.comparison import _ranking

    partial = {"orca": _row(0.4, 0.35, 0.45), "mibe": _row(0.99, 0.98, 1.0)}
    first, order = _ranking(partial, "dense")
    assert first.verdict == order.verdict == "not resolved"
    assert "only 2 of 7 methods" in first.ours and "sarl" in first.ours
    # beaten by a method that is there: that does not depend on the missing ones
    beaten = {**partial, "sarl": _row(1.0, 0.99, 1.0), "mibe": _row(0.8, 0.76, 0.83)}
    assert [c.verdict for c in _ranking(beaten, "dense")] == ["does not hold", "does not hold"]
    full = {m: _row(0.5, 0.45, 0.55) for m in ("orca", "cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn")}
    full["mibe"] = _row(0.99, 0.98, 1.0)
    assert [c.verdict for c in _ranking(full, "dense")] == ["holds", "holds"]

import numpy as np
import pytest

from mibe_lab.results.claims import claims
from mibe_lab.results.verdicts import contains, order_verdict, provisional  # noqa: F401
from mibe_lab.stats import bootstrap


def test_bootstrap_interval_brackets_the_statistic():
    rng = np.random.default_rng(1)
    a, b = rng.normal(12.0, 1.0, 400), rng.normal(11.0, 1.0, 400)
    lo, hi = bootstrap(lambda x, y: x.mean() - y.mean(), a, b)
    assert lo < a.mean() - b.mean() < hi and 0.7 < lo < hi < 1.3
    assert bootstrap(lambda x, y: x.mean() - y.mean(), a, b) == (lo, hi)  # fixed seed
    assert all(np.isnan(bootstrap(np.mean, np.zeros(0))))


def test_verdict_rules():
    assert order_verdict(0.1, 0.5) == "holds"
    assert order_verdict(-0.1, 0.5) == "not resolved"
    assert order_verdict(-0.5, -0.1) == "does not hold"
    assert contains((0.96, 0.98), 0.971) == "consistent"
    assert contains((0.99, 1.0), 0.971) == "differs (ours higher)"
    assert contains((0.90, 0.95), 0.971) == "differs (ours lower)"


def test_verdict_summary_sorts_every_verdict_the_claims_give():
    from mibe_lab.results.claims import Claim
    from mibe_lab.results.verdicts import verdict_group, verdict_summary

    found = [
        Claim("a first", "MIBE-DRL first", "x", "not resolved"),
        Claim("b gain", "0.194", "2.48 [2.10, 2.85]", "holds in sign, smaller than published (1 seed)"),
        Claim("c gain", "0.875", "-2.92 [-3.32, -2.52]", "does not hold (1 seed)"),
        Claim("d rate", "0.971", "0.995 [0.994, 0.996]", "differs (ours higher)"),
        Claim("e std", "1.603", "1.572 [1.442, 1.708]", "consistent"),
        Claim("f order", "first", "+0.1 [0.05, 0.2]", "holds"),
        Claim("g ranking", "first", "y", "not resolved"),
    ]
    assert [verdict_group(c.verdict) for c in found] == [
        "Not resolved",
        "Holds in sign, smaller than published",
        "Does not hold",
        "Differs from the published value",
        "Consistent with the published value",
        "Holds",
        "Not resolved",
    ]
    text = verdict_summary(found)
    headings = [line for line in text.splitlines() if line.startswith("**")]
    assert headings == [
        "**Holds in sign, smaller than published** (1)",
        "**Holds** (1)",
        "**Does not hold** (1)",
        "**Not resolved** (2)",
        "**Consistent with the published value** (1)",
        "**Differs from the published value** (1)",
    ]
    assert "* c gain: -2.92 [-3.32, -2.52] (published 0.875) *(1 seed)*" in text
    assert "* f order: +0.1 [0.05, 0.2] (published first)" in text.splitlines()
    with pytest.raises(ValueError, match="'maybe'.*'holds'"):
        verdict_group("maybe")
    # "holds" must not swallow "holdsX" or other words that merely start alike
    with pytest.raises(ValueError):
        verdict_group("holdsover")


def test_verdict_summary_covers_the_shipped_claims():
    from mibe_lab.results.verdicts import verdict_summary

    try:
        found = claims()
    except FileNotFoundError:
        pytest.skip("no shipped results")
    text = verdict_summary(found)
    assert sum(line.startswith("* ") for line in text.splitlines()) == len(found)


def test_claims_need_the_tables(tmp_path):
    with pytest.raises(FileNotFoundError, match="make reproduce"):
        claims(tmp_path)


# ----------------------------------------------------------------------------- paired comparisons
def test_paired_bootstrap_detects_a_known_shift():
    from mibe_lab.stats import paired_bootstrap

    # every pair differs by exactly 0.5 s: no resample can say otherwise
    assert paired_bootstrap([np.full(100, 0.5)] * 3) == (0.5, (0.5, 0.5))
    rng = np.random.default_rng(3)
    noisy = [0.5 + rng.normal(0.0, 0.3, 400) for _ in range(3)]
    estimate, (lo, hi) = paired_bootstrap(noisy)
    assert estimate == pytest.approx(np.concatenate(noisy).mean())
    assert 0.4 < lo < 0.5 < hi < 0.6 and order_verdict(lo, hi) == "holds"
    assert paired_bootstrap(noisy) == (estimate, (lo, hi))  # fixed seed


def test_paired_bootstrap_of_no_shift_is_not_resolved():
    from mibe_lab.stats import paired_bootstrap

    symmetric = [np.array([-1.0, 1.0] * 150)] * 3  # mean exactly 0
    estimate, (lo, hi) = paired_bootstrap(symmetric)
    assert estimate == 0.0 and lo < 0 < hi and order_verdict(lo, hi) == "not resolved"
    assert np.isnan(paired_bootstrap([np.zeros(0)])[0])


def test_paired_bootstrap_resamples_the_seeds():
    """Seeds +1, -1, +1 with no spread within a seed: the mean is 1/3, but one draw in 27 picks
    seed 1 three times (mean -1, above the 2.5% tail) and 8 in 27 never pick it (mean +1): the
    interval is [-1, 1]. A bootstrap over crowds alone would give the point 1/3."""
    from mibe_lab.stats import paired_bootstrap

    seeds = [np.ones(50), -np.ones(50), np.ones(50)]
    estimate, interval = paired_bootstrap(seeds)
    assert estimate == pytest.approx(1 / 3) and interval == (-1.0, 1.0)
    one_seed = paired_bootstrap([np.concatenate(seeds)])  # the same pairs as one seed
    assert 0 < one_seed[1][0] < 1 / 3 < one_seed[1][1] < 0.6


def test_t_975_table_and_expansion():
    from mibe_lab.stats import T_975, t_975

    assert t_975(1) == 12.706 and t_975(2) == 4.303 and t_975(30) == 2.042
    # the expansion joins the table, and tends to the normal 1.960
    assert abs(t_975(31) - 2.040) < 0.001 and abs(t_975(60) - 2.000) < 0.001
    assert abs(t_975(120) - 1.980) < 0.001 and 1.96 < t_975(10_000) < 1.9603
    assert list(T_975) == sorted(T_975, reverse=True)
    with pytest.raises(ValueError, match="df=0"):
        t_975(0)


def test_seed_interval_by_hand():
    """Seed means 1, 2, 3: mean 2, sd 1, half-width 4.303 / sqrt(3) = 2.4843."""
    from mibe_lab.stats import seed_interval

    seeds = [np.array([0.5, 1.5]), np.array([2.0, 2.0, 2.0]), np.array([3.0])]
    lo, hi = seed_interval(seeds)
    assert lo == pytest.approx(2 - 4.303 / np.sqrt(3)) and hi == pytest.approx(2 + 4.303 / np.sqrt(3))
    assert np.isnan(seed_interval([np.ones(5)])[0])  # one seed: no spread between seeds to measure
    assert seed_interval([np.ones(5), np.zeros(0), np.ones(3)]) == (1.0, 1.0)  # empty seeds left out


def test_mean_interval_by_hand():
    """Values 1, 2, 3: mean 2, sd 1, half-width 4.303 / sqrt(3); one value has no interval."""
    from mibe_lab.stats import mean_interval

    mean, (lo, hi) = mean_interval([3.0, 1.0, 2.0])
    assert (
        mean == 2.0
        and lo == pytest.approx(2 - 2.4843, abs=1e-4)
        and hi == pytest.approx(2 + 2.4843, abs=1e-4)
    )
    mean, (lo, hi) = mean_interval([0.25])
    assert mean == 0.25 and np.isnan(lo) and np.isnan(hi)
    with pytest.raises(ValueError, match="hold nan"):
        mean_interval([1.0, float("nan")])


def test_paired_intervals_cover_a_true_zero_95_percent_of_the_time_over_three_seeds():
    """The oracle: each seed's true difference drawn around 0 (sd 1.0 s between seeds), 200 crowds
    each with noise sd 1.0 s. The bootstrap alone covers 0 in about 72% of 300 trials; widened to
    the seeds' t interval (exact 95% coverage) it covers it at 95% within the trials' binomial
    noise (sd 1.3%)."""
    from mibe_lab.stats import paired_bootstrap, paired_interval

    rng = np.random.default_rng(7)
    boot = widened = 0
    trials = 300
    for _ in range(trials):
        diffs = [rng.normal(rng.normal(0.0, 1.0), 1.0, 200) for _ in range(3)]
        _, (lo, hi) = paired_bootstrap(diffs, draws=200)
        boot += lo <= 0 <= hi
        _, (lo, hi) = paired_interval(diffs, draws=200)
        widened += lo <= 0 <= hi
    assert boot / trials < 0.85
    assert widened / trials >= 0.925


def test_paired_widens_the_bootstrap_to_the_seeds_t_interval():
    from mibe_lab.results.pairing import paired

    # seeds' mean differences 1, 2, 3 s on every crowd: the bootstrap gives [1, 3], the t interval
    # 2 -+ 4.303 / sqrt(3)
    episodes, runs_a, runs_b = {}, {}, {}
    for k, shift in enumerate((1.0, 2.0, 3.0)):
        runs_a[k], runs_b[k] = f"a{k}", f"b{k}"
        episodes[f"a{k}"] = _episodes(["success"] * 20, [10.0 + shift] * 20)
        episodes[f"b{k}"] = _episodes(["success"] * 20, [10.0] * 20)
    result = paired(episodes, runs_a, runs_b, "time")
    assert result.estimate == pytest.approx(2.0) and (result.seeds, result.pairs) == (3, 60)
    assert result.interval == pytest.approx((2 - 4.303 / np.sqrt(3), 2 + 4.303 / np.sqrt(3)))
    one = paired(episodes, {0: "a0"}, {0: "b0"}, "time")
    assert one.interval == (1.0, 1.0)  # one seed: the bootstrap over crowds, nothing to widen


def _episodes(outcomes, times, first_crowd=2_000_000):
    return [
        {"seed": first_crowd + i, "outcome": o, "time": float(t), "min_separation": 0.1}
        for i, (o, t) in enumerate(zip(outcomes, times, strict=True))
    ]


def test_pairing_is_by_crowd_and_seed():
    from mibe_lab.results.pairing import paired, paired_differences

    rng = np.random.default_rng(0)
    crowds = 300
    hard = rng.uniform(9.0, 16.0, (2, crowds))  # crowds differ far more than the methods do
    episodes = {}
    for k, suffix in enumerate(("", "_seed1")):
        ok = ["success"] * crowds
        episodes[f"a{suffix}"] = _episodes(ok, hard[k] + 0.1 + rng.normal(0, 0.05, crowds))
        episodes[f"b{suffix}"] = _episodes(ok, hard[k])
    runs_a, runs_b = {0: "a", 1: "a_seed1"}, {0: "b", 1: "b_seed1"}
    same = paired(episodes, runs_a, runs_b, "time")
    assert same.seeds == 2 and same.pairs == 2 * crowds
    assert 0.09 < same.interval[0] < 0.1 < same.interval[1] < 0.11  # the 0.1 s shift, sharply
    # the rows' order in the file does not matter: crowds are matched by their seed
    reversed_rows = {**episodes, "b": episodes["b"][::-1]}
    assert paired(reversed_rows, runs_a, runs_b, "time") == same
    # another method's times on other crowds: the same values, unpaired, hide the shift
    perm = rng.permutation(crowds)
    shuffled = dict(episodes)
    for name in ("b", "b_seed1"):
        shuffled[name] = [
            {**e, "time": episodes[name][j]["time"]} for e, j in zip(episodes[name], perm, strict=True)
        ]
    broken = paired(shuffled, runs_a, runs_b, "time")
    assert broken.interval[1] - broken.interval[0] > 20 * (same.interval[1] - same.interval[0])
    assert order_verdict(*broken.interval) == "not resolved"
    # seed k meets seed k only; a seed only one method has is left out
    only_a = paired(episodes, {**runs_a, 2: "a"}, runs_b, "time")
    assert only_a == same
    diffs = paired_differences(episodes, runs_a, {0: "b_seed1", 1: "b"}, "time")
    assert not np.allclose(diffs[0], paired_differences(episodes, runs_a, runs_b, "time")[0])


def test_navigation_time_pairs_only_crowds_both_succeeded():
    from mibe_lab.results.pairing import paired, paired_differences

    episodes = {
        "a": _episodes(["success", "success", "collision", "success"], [10, 11, 3, 12]),
        "b": _episodes(["success", "timeout", "success", "success"], [9, 30, 9, 10]),
    }
    assert list(paired_differences(episodes, {0: "a"}, {0: "b"}, "time")[0]) == [1.0, 2.0]
    assert list(paired_differences(episodes, {0: "a"}, {0: "b"}, "success")[0]) == [0.0, 1.0, -1.0, 0.0]
    one = paired(episodes, {0: "a"}, {0: "b"}, "time")
    assert (one.seeds, one.pairs, one.estimate) == (1, 2, 1.5) and "1 seed, 2 pairs" in one.text(2)
    with pytest.raises(ValueError, match="metric="):
        paired_differences(episodes, {0: "a"}, {0: "b"}, "speed")


def _method_episodes(success_by_method, crowds=400, seeds=(0,)):
    """Episodes where method m succeeds on the first success * crowds crowds of every seed."""
    from mibe_lab.naming import run_name

    episodes = {}
    for m, success in success_by_method.items():
        for k in (0,) if m == "orca" else seeds:
            ok = int(round(success * crowds))
            outcomes = ["success"] * ok + ["collision"] * (crowds - ok)
            episodes[run_name(m, k)] = _episodes(outcomes, [12.0] * crowds)
    return episodes


def test_a_ranking_over_part_of_the_methods_is_not_resolved():
    from mibe_lab.results.claims import _ranking

    partial = _method_episodes({"orca": 0.4, "mibe": 0.99})
    first, order = _ranking(dict.fromkeys(partial), partial, "dense")
    assert first.verdict == order.verdict == "not resolved"
    assert "only 2 of 7 methods" in first.ours and "sarl" in first.ours
    # beaten by a method that is there: that does not depend on the missing ones
    beaten = _method_episodes({"orca": 0.4, "sarl": 1.0, "mibe": 0.8})
    verdicts = [c.verdict for c in _ranking(dict.fromkeys(beaten), beaten, "dense")]
    assert verdicts == ["does not hold (1 seed)", "does not hold (1 seed)"]
    full = _method_episodes({m: 0.5 for m in ("orca", "cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn")})
    full.update(_method_episodes({"mibe": 0.99}))
    first, order = _ranking(dict.fromkeys(full), full, "dense")
    assert [first.verdict, order.verdict] == ["holds (1 seed)", "holds (1 seed)"]
    assert "sarl +0.490" in first.ours and "(1 seed, 400 pairs)" in first.ours
    assert order.ours.startswith("mibe (1) > ")


def test_a_verdict_on_one_training_seed_is_marked_and_three_seeds_are_not():
    from mibe_lab.results.claims import _ranking

    assert provisional("holds", 1) == "holds (1 seed)"
    assert provisional("does not hold", 1) == "does not hold (1 seed)"
    assert provisional("not resolved", 1) == "not resolved"  # nothing decided, nothing to mark
    assert provisional("holds", 3) == "holds"
    learned = ("cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn")
    three = _method_episodes({"orca": 0.4, **{m: 0.5 for m in learned}}, seeds=(0, 1, 2))
    three.update(_method_episodes({"mibe": 0.99}, seeds=(0, 1, 2)))
    first, order = _ranking(dict.fromkeys(["orca", *learned, "mibe"]), three, "dense")
    assert [first.verdict, order.verdict] == ["holds", "holds"]
    # one comparison on one seed: the verdict rests on it, so it is marked
    one = {k: v for k, v in three.items() if not k.startswith("sarl_seed")}
    first, _ = _ranking(dict.fromkeys(["orca", *learned, "mibe"]), one, "dense")
    assert first.verdict == "holds (1 seed)" and "sarl +0.490 [" in first.ours


def test_ranking_pairs_seed_k_with_seed_k_and_orca_with_every_seed():
    from mibe_lab.results.claims import _ranking

    episodes = _method_episodes({"orca": 0.4, "sg_dqn": 0.9, "mibe": 0.95}, seeds=(0, 1, 2))
    episodes.update(_method_episodes({"sarl": 0.9}))  # one seed only
    first, order = _ranking({m: None for m in ("orca", "sarl", "sg_dqn", "mibe")}, episodes, "dense")
    assert "MIBE 0.950 over 3 seeds" in first.ours
    parts = dict(part.split(" ", 1) for part in first.ours.split("MIBE minus ")[1].split("; "))
    assert parts["orca"].startswith("+0.550 [") and "(3 seeds, 1200 pairs)" in parts["orca"]
    assert parts["sg_dqn"].startswith("+0.050 [") and "(3 seeds, 1200 pairs)" in parts["sg_dqn"]
    assert parts["sarl"].startswith("+0.050 [") and "(1 seed, 400 pairs)" in parts["sarl"]
    assert first.verdict == "not resolved"  # holds among 4 of 7 methods only
    assert order.ours.startswith("mibe (3) > ") and "orca (1)" in order.ours


def test_ablation_gain_is_paired_and_says_how(tmp_path):
    import csv

    from mibe_lab.naming import run_name
    from mibe_lab.results.claims import _ablation_claims
    from mibe_lab.results.files import CUMULATIVE, Job

    rng = np.random.default_rng(0)
    hard = rng.uniform(10.0, 16.0, 200)
    # each cumulative step 0.8 s faster on every crowd (+Action: the paper's 0.788, within noise)
    with (tmp_path / "episodes_dense.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["method", "seed", "outcome", "time", "min_separation"])
        for step, (name, planning) in enumerate(CUMULATIVE):
            for k in (0, 1, 2) if name == "mibe" else (0,):
                label = Job("dense", run_name(name, k), planning).label
                times = hard - 0.8 * step + rng.normal(0, 0.05, hard.size)
                for i, t in enumerate(times):
                    outcome = "collision" if i < 10 * step else "success"
                    writer.writerow([label, 2_000_000 + i, outcome, f"{t:.2f}", "0.1"])
    (tmp_path / "table4_ablation_dense.csv").write_text("method\nx\n")
    gains = {c.claim.split(": ")[1].split(" shortens")[0]: c for c in _ablation_claims(tmp_path)}
    assert set(gains) == {"+Network", "+Reward", "+Action"}
    network, action = gains["+Network"], gains["+Action"]
    assert "(1 seed, 190 pairs)" in network.claim and "both succeeded" in network.claim
    assert "(3 seeds, 510 pairs)" in action.claim  # 170 crowds both succeeded, seeds 0-2
    # 0.80 against 0.875, on one seed; +Action has three, so its verdict is not marked
    assert network.verdict == "holds in sign, smaller than published (1 seed)"
    assert action.verdict == "holds" and action.ours.startswith("0.80 [")


def test_seeds_to_resolve_by_hand():
    from mibe_lab.stats import seeds_to_resolve

    # sd 1 s: 3 seeds give a half-width of 4.303 / sqrt(3) = 2.484 s, 2 seeds 12.706 / sqrt(2) = 8.98 s
    assert seeds_to_resolve(2.5, 1.0) == 3
    assert seeds_to_resolve(2.4, 1.0) == 4  # 3.182 / 2 = 1.591
    assert seeds_to_resolve(-2.5, 1.0) == 3  # the sign does not matter
    # the published +Network gain: 10 seeds give 2.262 / sqrt(10) = 0.715, 11 give 2.228 / sqrt(11) = 0.672
    assert seeds_to_resolve(0.693, 1.0) == 11
    assert seeds_to_resolve(0.5, 0.0) == 2  # seeds that agree exactly: two suffice
    assert seeds_to_resolve(0.0, 1.0) is None and seeds_to_resolve(0.01, 1.0, limit=50) is None
    for bad in ({"gap": float("nan"), "sd": 1.0}, {"gap": 1.0, "sd": -1.0}, {"gap": 1.0, "sd": float("inf")}):
        with pytest.raises(ValueError, match="must be"):
            seeds_to_resolve(**bad)
    with pytest.raises(ValueError, match="limit=1"):
        seeds_to_resolve(1.0, 1.0, limit=1)

"""Hand-built cases for every verdict rule (``mibe_lab.results.verdicts``) and the claims built on them."""

import numpy as np
import pytest

from mibe_lab.results.verdicts import (
    RULES,
    contains,
    family_level,
    family_verdict,
    gain_verdict,
    order_verdict,
    provisional,
    rules_markdown,
    verdict_group,
)


def test_a_published_value():
    assert contains((0.96, 0.98), 0.971) == "consistent"
    assert contains((0.99, 1.0), 0.971) == "differs (ours higher)"
    assert contains((0.90, 0.95), 0.971) == "differs (ours lower)"


def test_an_ordering():
    assert order_verdict(0.1, 0.5) == "holds"
    assert order_verdict(-0.5, -0.1) == "does not hold"
    assert order_verdict(-0.1, 0.5) == "not resolved"


def test_a_family_is_judged_on_its_bonferroni_intervals():
    assert family_level(6) == pytest.approx(1 - 0.05 / 6) and family_level(1) == 0.95
    with pytest.raises(ValueError, match="m=0"):
        family_level(0)
    assert family_verdict([(0.1, 0.3), (0.2, 0.4)]) == "holds"
    assert family_verdict([(0.1, 0.3), (-0.2, 0.4)]) == "not resolved"
    assert family_verdict([(0.1, 0.3), (-0.4, -0.2)]) == "does not hold"
    assert family_verdict([]) == "not resolved"
    # with a margin: every interval must clear it; one wholly below it refutes the claim
    assert family_verdict([(0.3, 0.5), (0.25, 0.4)], margin=0.235) == "holds"
    assert family_verdict([(0.1, 0.5)], margin=0.235) == "not resolved"
    assert family_verdict([(0.3, 0.5), (0.0, 0.2)], margin=0.235) == "does not hold"


def test_a_gain_of_published_size():
    g = 0.788
    assert gain_verdict(0.5, 1.0, g) == "holds"  # excludes 0, reaches g
    assert gain_verdict(0.9, 1.2, g) == "holds"  # larger than published
    assert gain_verdict(0.1, 0.5, g) == "holds in sign, smaller than published"
    assert gain_verdict(-0.11, 0.31, g) == "does not hold"  # g ruled out, no gain shown (dense +Action)
    assert gain_verdict(-0.5, -0.1, g) == "does not hold"
    assert gain_verdict(-2.26, 0.73, 0.693) == "not resolved"  # contains both 0 and g
    with pytest.raises(ValueError, match="published=0"):
        gain_verdict(0.1, 0.2, 0)


def test_the_one_seed_mark_and_the_vocabulary():
    assert provisional("holds", 1) == "holds (1 seed)"
    assert provisional("not resolved", 1) == "not resolved"
    assert provisional("not testable", 1) == "not testable"
    assert provisional("does not hold", 3) == "does not hold"
    groups = [
        verdict_group(v)
        for v in (
            "holds",
            "holds in sign, smaller than published (1 seed)",
            "does not hold",
            "not resolved",
            "not testable",
            "consistent",
            "differs (ours lower)",
        )
    ]
    assert groups == [
        "Holds",
        "Holds in sign, smaller than published",
        "Does not hold",
        "Not resolved",
        "Not testable",
        "Consistent with the published value",
        "Differs from the published value",
    ]
    text = rules_markdown()
    assert text.count("\n") == len(RULES) - 1 and "Bonferroni" in text


def _episodes(outcomes, unsafe, separation, first_crowd=2_000_000):
    return [
        {"seed": first_crowd + i, "outcome": o, "time": 10.0, "min_separation": s, "unsafe_steps": u}
        for i, (o, u, s) in enumerate(zip(outcomes, unsafe, separation, strict=True))
    ]


def test_safety_and_separation_pair_per_episode():
    from mibe_lab.results.pairing import episode_safety, paired_differences

    # 10 s = 40 steps: 4 unsafe steps is a safety rate of 0.9
    a = _episodes(["success", "collision"], [0, 4], [0.5, -0.1])
    b = _episodes(["success", "success"], [4, 0], [0.2, 0.3])
    assert episode_safety(a[1]) == pytest.approx(0.9)
    safety = paired_differences({"a": a, "b": b}, {0: "a"}, {0: "b"}, "safety")[0]
    assert safety == pytest.approx([0.1, -0.1])
    separation = paired_differences({"a": a, "b": b}, {0: "a"}, {0: "b"}, "separation")[0]
    assert separation == pytest.approx([0.3, -0.4])
    with pytest.raises(ValueError, match="unsafe_steps"):
        episode_safety({"time": 10.0, "unsafe_steps": None})


def test_safest_is_a_family_and_carries_its_seeds_needed():
    from mibe_lab.naming import run_name
    from mibe_lab.results.claims import _safest

    rng = np.random.default_rng(0)
    crowds = 200
    episodes = {}
    for k in (0, 1, 2):
        for name, unsafe, sep in (("mibe", 0, 0.45), ("sarl", 2, 0.25), ("sg_dqn", 0, 0.44)):
            episodes[run_name(name, k)] = _episodes(
                ["success"] * crowds, [unsafe] * crowds, sep + rng.normal(0, 0.02, crowds) + 0.01 * k
            )
    table = dict.fromkeys(("mibe", "sarl", "sg_dqn"))
    safety, separation = _safest(table, episodes, "dense")
    assert "a family of 2" in safety.claim and "family-adjusted" in safety.ours
    # safer than SARL on every episode, level with SG-D3QN: not resolved as a family
    assert safety.verdict == "not resolved" and "only 3 of 7 methods" in safety.ours
    assert [name for name, _, _ in safety.comparisons] == ["sarl", "sg_dqn"]
    for _, raw, adjusted in separation.comparisons:
        assert adjusted.interval[0] <= raw.interval[0] and adjusted.interval[1] >= raw.interval[1]
        assert adjusted.level == pytest.approx(1 - 0.05 / 2)
    needed = {name: (gap, k) for name, gap, k in separation.seeds_needed}
    assert needed["sarl"][1] == 2 and needed["sarl"][0] == pytest.approx(0.2, abs=0.01)  # seeds agree


def test_the_qualitative_cases_are_not_testable():
    from mibe_lab.results.claims import claims

    try:
        found = claims()
    except FileNotFoundError:
        pytest.skip("no shipped results")
    cases = [c for c in found if "qualitative case" in c.claim]
    assert cases and all(c.verdict == "not testable" for c in cases)

"""``data/results/comparison.md``: our reproduction beside the paper, written whole from the results.

``comparison_markdown(folder)`` joins the fixed description of the protocol (what is the same as the
paper and what is ours, how the intervals are computed, the selection caveats) with every result
piece of ``mibe_lab.results.reading``, the verdict rules and the claims table. No result number in
it is typed: ``mibe_lab.results.generated`` writes it, and a test checks the committed file.
"""

from __future__ import annotations

import math
from pathlib import Path

from mibe_lab.results.claims import claims, claims_markdown
from mibe_lab.results.files import TABLE_NAMES, read_table
from mibe_lab.results.reading import (
    SCENE_NAMES,
    cumulative_table,
    diagnosis_table,
    direction_table,
    late_trends,
    seeds_table,
    targets,
)

SAME_AND_OURS = """## What is the same as the paper, and what is not

* **Same**: the scenes (5 circle-crossing humans who take new goals; 5 circle + 5 square crossers),
  the invisible robot, the 81 holonomic actions, every constant of the paper's "Implementation
  details" (`mibe_lab.config`), and its metrics (safety rate = share of steps with every human
  beyond d_safe; time std over successes).
* **Ours, where the paper is silent** (each reading is in its module's docstring): CrowdNav's
  training recipe for every method; imitation of ORCA where the method's authors used it; the
  baselines' published rewards; planning as each baseline's authors publish it; a value projection
  in the GAT layer; the readings of eq. 17-25.
* **Training length and memory**: the paper gives neither. Every run trains the CrowdNav family's
  10,000 episodes with the same update ratio; MIBE-DRL's GRU acts, trains and validates on the same
  4-state window, the memory the recipe study chose on validation crowds (`recipe_study.md`).
* **The paper's Tables 1-4 are images**; what we can check are the numbers its text states: the
  claims below."""

INTERVALS = """How the intervals are computed:
* Paired claims: training seed k of one method meets seed k of the other on the same test crowd;
  ORCA, not trained, meets every seed. The interval is a hierarchical bootstrap (the seeds, then
  the crowds within each drawn seed, 2,000 resamples, fixed seed), widened to cover the t interval
  over the seeds' mean differences. With three seeds the t interval is almost always the wider
  one, so in effect these are t intervals over three seed means.
* Navigation times pair only the crowds where both runs succeeded; each claim says how many seeds
  and pairs it used.
* Rates of single rows: Wilson intervals over episodes; the safety rate: an interval clustered by
  episode (`stats.cluster_ratio_interval`), since the steps of one episode are not independent;
  the time std: a bootstrap over the successful episodes."""

SELECTION = """## Two selection caveats

* Every shipped checkpoint is its run's best validation checkpoint, chosen by validating *with*
  tree search where the method has it. The greedy rows of Tables 3-4 use those same checkpoints,
  which favours the tree-search rows over the greedy ones.
* Ties in validation success are broken by the shorter validation time
  (`TrainConfig.checkpoint_select`). That rule was adopted after the test results of three runs
  were known. It uses validation crowds only, but its adoption was not blind."""

NOT_DONE = """## What we did not do

* Tune anything on the test crowds, or the reward constants at all: they are the paper's.
* Add seeds for the claims that need them (the table above says how many).
* Tune each baseline's update ratio on validation crowds, as the recipe study did for MIBE-DRL.
* Other CPUs: the shipped results repeat step for step on the CPU that made them
  (`platform.json`, an AVX2 CPU); `check_avx2.md` says what moves between AVX2 and AVX-512."""


def _shield_line(folder: Path) -> str:
    lines = []
    for scene in SCENE_NAMES:
        plain = read_table(TABLE_NAMES[scene], folder)
        shielded = read_table(f"table_shield_{scene}", folder)
        learned = [m for m in shielded if m != "orca" and m in plain]
        low = min(shielded[m]["success_rate"] for m in learned)
        high = max(shielded[m]["success_rate"] for m in learned)
        mibe_before, mibe_after = plain["mibe"]["collision_rate"], shielded["mibe"]["collision_rate"]
        lines.append(
            f"* {scene} (seed 0): every learned method succeeds on {low:.3f}-{high:.3f} of the crowds inside "
            f"the shield; MIBE-DRL's collisions go from {mibe_before:.3f} to {mibe_after:.3f} "
            f"(`table_shield_{scene}.md`)."
        )
    return "\n".join(lines)


def _transfer(folder: Path) -> str:
    found = [c for c in claims(folder) if c.claim.startswith("crowdnav_classic")]
    lines = ["| claim | published | ours | verdict |", "|---|---|---|---|"]
    lines += [f"| {c.claim.split(': ', 1)[1]} | {c.published} | {c.ours} | {c.verdict} |" for c in found]
    return "\n".join(lines)


def _trend_lines() -> str:
    out = []
    for scene in SCENE_NAMES:
        t = late_trends(scene)
        (s, (s_lo, s_hi)), (m, (m_lo, m_hi)) = t["success_change"], t["time_change"]
        out.append(
            f"* {scene}, {t['runs']} runs: success {s:+.3f} [{s_lo:+.3f}, {s_hi:+.3f}], time {m:+.2f} "
            f"[{m_lo:+.2f}, {m_hi:+.2f}] s (the last 5 validations against the 5 before; for "
            f"{t['runs_with_these_windows']} runs, episodes {t['last'][0]:,}-{t['last'][1]:,} against "
            f"{t['before'][0]:,}-{t['before'][1]:,})."
        )
    if not all(math.isfinite(late_trends(s)["success_change"][0]) for s in SCENE_NAMES):
        out.append("* Some runs have too few validations to compare.")
    return "\n".join(out)


def comparison_markdown(folder: Path) -> str:
    """The whole of ``comparison.md`` from the results in ``folder``."""
    parts = [
        "# Our reproduction beside the paper",
        "",
        "Every number below is generated from `data/results` (`mibe_lab.results.report`): 500 fixed test "
        "crowds per scene, the same for every method and training seed. Nothing was tuned on the test "
        "crowds; the recipe's open choices were decided on validation crowds (`recipe_study.md`).",
        "",
        SAME_AND_OURS,
        "",
        "## The claims, checked",
        "",
        INTERVALS,
        "",
        claims_markdown(folder),
        "",
        "## Reading them",
        "",
        "**1. Success and time over the training seeds** (mean ± sd):",
        "",
        seeds_table(folder),
        "",
        "**2. The direction reward explains most of MIBE-DRL's results.** Eq. 17 charges the angle "
        "between the motion and the APF force whatever the speed; the goal's attraction dwarfs a nearby "
        "human's repulsion, so the force points almost straight at the goal, and creeping along it costs "
        "nothing. The networks trained with it move slower, turn less and stay farther from people. "
        "Behaviour over the seeds:",
        "",
    ]
    for scene in SCENE_NAMES:
        parts += [f"{scene}:", "", diagnosis_table(folder, scene), ""]
    parts += [
        "Its paired effect, the same network with and without it:",
        "",
        direction_table(folder),
        "",
        "**3. The ablation rows** (Tables 3-4, the paper's cumulative rows over the seeds):",
        "",
        cumulative_table(folder),
        "",
        "**4. The safety shield** (`mibe_lab.policies.shield`, notebook 13):",
        "",
        _shield_line(folder),
        "",
        "**5. Did 10,000 episodes suffice?** The mean change of validation at the end of the runs, on "
        "validation crowds only:",
        "",
        _trend_lines(),
        "",
        "**6. The SARL paper's setting (`crowdnav_classic`)**: ORCA checks the simulator and the metrics; "
        "the learned rows are our general_dense models acting where humans stop at their goals, a "
        "transfer test, not retrained models:",
        "",
        _transfer(folder),
        "",
        SELECTION,
        "",
        "## Targets of this reproduction",
        "",
        targets(folder),
        "",
        NOT_DONE,
    ]
    return "\n".join(parts)

# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 11 · Evaluation: Tables 1-2 and Figs 7-8
#
# **What you will learn:** the verdict on the paper's claims, the metrics and intervals behind Tables 1-2, and how many seeds a claim needs. **Needs:** lesson 10. **Time:** about 25 minutes.
#
# Every method meets the **same 500 test crowds** of each scene (fixed seeds, `mibe_lab.evaluate.
# PHASE_SEEDS["test"]`, never used while training), and is scored by the paper's metrics:
#
# * **success / collision / timeout rate** over the 500 episodes, each with a 95% Wilson interval;
# * **navigation time**: mean time of the successful episodes (with a 95% interval of the mean);
# * **safety rate**: the fraction of all steps where every human is farther than $d_{safe} = 0.2$ m
#   (surface to surface), the complement of CrowdNav's "frequency of being in danger";
# * **time std**: the standard deviation of the navigation time over successes (the paper's
#   "stability").
#
# Learned methods act greedily (no exploration) from their best validation checkpoint; the Q methods
# plan with their tree search. A recurrent network (MIBE-DRL's GRU) rebuilds its memory at every step
# from the last 4 states, the window it was trained on (`QPlanningPolicy(memory="window")`; carrying
# the memory through the whole episode feeds it histories it never saw in training).
#
# `make reproduce` evaluates every shipped checkpoint and writes the tables to `data/results`; this
# notebook reads them (it never recomputes them), then re-runs a few episodes live to show that the
# stored numbers come from the shipped models.

# %%
# %matplotlib inline
import torch
from IPython.display import Markdown, display

from mibe_lab import settings
from mibe_lab.evaluate import format_table
from mibe_lab.results.claims import claims
from mibe_lab.results.files import read_episodes, read_table, results_dir
from mibe_lab.results.reading import headline, seeds_table
from mibe_lab.results.reproduce import BATCH, evaluate_job, plan_jobs
from mibe_lab.results.tables import stored_outcomes
from mibe_lab.results.verdicts import verdict_summary
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.results_plot import plot_metric_bars

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

torch.set_num_threads(1)
print("fast mode:", settings.FAST)

# %% [markdown]
# ## The verdict first
# Generated from the shipped tables (`mibe_lab.results.reading.headline`, the README's first
# paragraph); the rest of this lesson shows where it comes from.

# %%
# NBVAL_CHECK_OUTPUT
display(Markdown(headline(results_dir()).split("\n\n![")[0]))

# %% [markdown]
# ![MIBE-DRL's speed along the route against the same network trained with the position reward alone](../data/results/fig_speed_along_route.png)

# %% [markdown]
# ## Table 1: general dense scene (5 humans who keep walking)

# %%
# NBVAL_CHECK_OUTPUT
table1 = read_table("table1_general_dense")
display(Markdown(format_table(table1)))

# %%
plot_metric_bars(table1, keys=("success_rate", "nav_time", "safe_rate", "nav_time_std"),
                 title="Table 1, general dense: 500 test episodes")

# %% [markdown]
# ## Table 2: dense scene (5 circle + 5 square crossers)

# %%
# NBVAL_CHECK_OUTPUT
table2 = read_table("table2_dense")
display(Markdown(format_table(table2)))

# %%
plot_metric_bars(table2, keys=("success_rate", "nav_time", "safe_rate", "nav_time_std"),
                 title="Table 2, dense: 500 test episodes")

# %% [markdown]
# ## Figs 7-8: one test case, every method
# Test case 0 of each scene, drawn by `make reproduce` in the paper's style (time labels every 4 s,
# humans' starts as pentagons, turning points as squares). The shipped files
# `data/results/fig7_general_dense.png` and `fig8_dense.png`, shown by reference:
#
# ![Fig. 7: test case 0 of the general dense scene, every method](../data/results/fig7_general_dense.png)
#
# ![Fig. 8: test case 0 of the dense scene, every method](../data/results/fig8_dense.png)

# %% [markdown]
# ## Training seeds
# One training run is one sample of a noisy process. Every learned method and ablation network is
# trained with seeds 0, 1 and 2 under the same protocol (`mibe_lab.train.plan.PLAN`: 10,000 episodes
# each, the same update ratio); Tables 1-2 above are the seed-0 runs. The seed tables give each row
# as the mean ± sd over the seeds shipped (the `seeds` column says how many), the pooled rate over
# all their test episodes, and every run's episodes, updates and wall time. The spread across seeds
# says how much of a gap between two methods a single run can show by chance.
#
# The compact view below gives success, time and safety as mean ± sd over the seeds for both scenes;
# the full seed tables, with pooled intervals and every run's budget, are
# [`table1_seeds_general_dense.md`](../data/results/table1_seeds_general_dense.md) and
# [`table2_seeds_dense.md`](../data/results/table2_seeds_dense.md).

# %%
# NBVAL_CHECK_OUTPUT
display(Markdown(seeds_table(results_dir())))

# %% [markdown]
# ## The SARL paper's setting
# `crowdnav_classic`: humans stop at their goals, as in CrowdNav and the SARL paper's Table I
# (invisible robot). The learned rows are the general dense checkpoints acting there, not models
# retrained for it; ORCA needs no training and lands on the published 0.43 / 10.86 s.

# %%
# NBVAL_CHECK_OUTPUT
from mibe_lab.results.published import SARL_TABLE_CROWDNAV

classic = read_table("table_crowdnav_classic")
print(f"{'method':8s} {'ours: success':>22s} {'nav. time':>9s} | {'SARL paper':>10s} {'time':>6s}")
for method, row in classic.items():
    pub = SARL_TABLE_CROWDNAV.get(method)
    lo, hi = row["success_rate_ci"]
    theirs = f"{pub['success_rate']:10.2f} {pub['nav_time']:6.2f}" if pub else f"{'-':>10s} {'-':>6s}"
    print(f"{method:8s} {row['success_rate']:7.3f} [{lo:.3f}, {hi:.3f}] {row['nav_time']:9.2f} | {theirs}")

# %% [markdown]
# ## Live check: the stored numbers come from the shipped models
# Re-run the first test episodes of every general dense row and compare episode by episode with the
# stored outcomes (`data/results/episodes_general_dense.csv`). The evaluation batches 25 episodes at a
# time, so the first batch is reproduced exactly (`tests/test_reproduce.py` checks every scene).

# %%
# NBVAL_CHECK_OUTPUT
stored = read_episodes("general_dense")
n = BATCH
for job in [j for j in plan_jobs("general_dense") if j.planning is None and "_seed" not in j.name]:
    _, records, _ = evaluate_job(job, n)
    mine = stored_outcomes(records)  # (crowd seed, outcome, time to 0.01 s), as the csv stores them
    theirs = [(e["seed"], e["outcome"], f"{e['time']:.2f}") for e in stored[job.label][:n]]
    print(f"{job.label:14s} {sum(a == b for a, b in zip(mine, theirs, strict=True))}/{n} episodes identical, "
          f"{sum(o == 'success' for _, o, _ in mine)} successes")

# %% [markdown]
# ## Do the paper's claims hold?
# `mibe_lab.results.claims` checks each claim the paper makes in words against these tables, with
# intervals. Comparisons between methods are *paired*: seed k of one method against seed k of the
# other on the same test crowds (times only where both succeeded), with a bootstrap that resamples
# the seeds, then the crowds within each, widened with two or more seeds to the t interval over the
# seeds' means (three seeds are too few for a bootstrap alone); every claim says how many seeds and
# pairs it used. A decided verdict that rests on one training seed is marked *(1 seed)*: the
# bootstrap can then resample only the crowds, so it compares those two trained networks, not the
# two methods.
# Each claim with its comparisons and intervals is in [`claims.md`](../data/results/claims.md);
# [`comparison.md`](../data/results/comparison.md) discusses where and why we differ. Below, the
# claims sorted by verdict (`results.verdicts.verdict_summary`), by the written rules of
# `mibe_lab.results.verdicts`. A claim over a family ("MIBE-DRL first" against six methods) judges
# each comparison at level $1 - 0.05/m$ (Bonferroni), so that all $m$ hold together at 95%; both
# intervals are shown. The t quantile is 4.3 with three seeds and 12.7 with two, so a paired interval
# over two seeds is wide whenever they disagree.

# %%
# NBVAL_CHECK_OUTPUT
display(Markdown(verdict_summary(claims())))

# %% [markdown]
# ## How many seeds would settle a claim?
# With k training seeds the interval of a paired comparison is at least the t interval over the k
# seeds' mean differences: half-width $t_{0.975}(k-1)\,s/\sqrt{k}$, where $s$ is the standard
# deviation of those means across seeds. A true gap $g$ is resolved once the half-width is below
# $|g|$ (`stats.seeds_to_resolve`). Each claim has its own $s$: the spread of *its* comparison's
# seed means. Below, for each paired claim, the seeds its hardest comparison needs (the gap: the
# published size, or else our estimate) at that comparison's own spread; `claims.md` lists every
# comparison's.

# %%
# NBVAL_CHECK_OUTPUT
for claim in claims():  # one line per claim: its hardest comparison
    rows = [(k is None, k or 0, name, raw.seed_sd, gap)
            for (name, raw, _), (_, gap, k) in zip(claim.comparisons, claim.seeds_needed, strict=True)]
    if rows:
        never, k, name, sd, gap = max(rows)
        need = "more than 1000" if never else str(k)
        print(f"{claim.claim.split(' (')[0][:58]:58s} {need:>14s} seeds (against {name}: gap {gap:+.3f}, "
              f"s = {sd:.3f})")

# %% [markdown]
# ## Summary
# * Tables 1-2 score every method on the same 500 test crowds per scene: rates with 95% Wilson
#   intervals, navigation time with the interval of its mean, the safety rate over steps and the
#   time's standard deviation.
# * The stored numbers come from the shipped models: re-running the first batch of test episodes
#   reproduces them episode by episode.
# * The training seeds show how far one run can move a method; a gap between two methods smaller
#   than that spread is not a finding.
# * Sorted by verdict, the claims above say which of the paper's statements our seeds decide, by
#   rules written before the numbers (`mibe_lab.results.verdicts`); `data/results/comparison.md` has
#   the reading.
# * `mibe_lab.results.claims` checks the paper's claims with intervals; `data/results/comparison.md`
#   discusses where we differ.
# * Each claim needs as many seeds as its own spread between seeds demands: the table above prints
#   them (notebook 09 shows what longer training at this recipe does).
#
# ## Exercises
# 1. **A per-episode safety rate.** The safety rate counts steps, and steps of one episode are not
#    independent (the tables cluster its interval by episode). Another view counts episodes. Write
#    `episode_safety(min_separation, d_safe)`: the fraction of episodes whose closest approach stays farther than $d_{safe}$, with its Wilson
#    interval, as `(rate, low, high)`. `check_episode_safety` checks it; then apply it to
#    `read_episodes` (`min_separation`) and compare with the tables' step-based rate.
# 2. Evaluate one checkpoint with a different planning depth: `mibe-lab evaluate --method mibe
#    --checkpoint data/checkpoints/general_dense/mibe.pt --planning-depth 3 --episodes 100`.

# %%
from mibe_lab.exercises import check_episode_safety, solutions


def episode_safety(min_separation, d_safe):
    raise NotImplementedError  # your code here


passed = check_episode_safety(episode_safety)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.episode_safety`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_episode_safety(solutions.episode_safety)
episodes = read_episodes("general_dense")
print("general dense, 500 test episodes: safe episodes (closest approach > 0.2 m) against safe steps")
for label, row in table1.items():
    rate, low, high = solutions.episode_safety([e["min_separation"] for e in episodes[label]], 0.2)
    print(f"{label:8s} episodes {rate:.3f} [{low:.3f}, {high:.3f}] | steps {row['safe_rate']:.3f}")

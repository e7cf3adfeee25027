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
# # 17 · Appendix: how the training recipe was decided, and whether it trained long enough
#
# **What you will learn:** how the parts of MIBE-DRL's recipe the paper leaves open were chosen on
# validation crowds, and how to tell from validation alone whether a fixed budget of 10,000
# episodes was enough. **Needs:** lesson 09 (the training loop). **Time:** about 20 minutes.
#
# Both questions are about the protocol rather than the method, so they sit here, after the
# course: lesson 09 shows the loop every method trains with, this appendix why its settings are
# what they are.

# %%
from mibe_lab.config import TrainConfig
from mibe_lab.naming import campaign_names
from mibe_lab.results.reading import late_trends
from mibe_lab.results.training_logs import training_log
from mibe_lab.train import recipe_study

scenes = ("general_dense", "dense")

# %% [markdown]
# ## The recipe study: decided on validation crowds
# Several choices of MIBE-DRL's recipe are not pinned down by the paper. `mibe_lab.train.recipe_study`
# changes one at a time from the recipe every earlier run used (`BASE`) and trains each variant for
# the same 4000 episodes (the whole $\epsilon$ schedule) on two training seeds:
#
# | variant | what changes |
# |---|---|
# | `centre` | $d_i$, $d_{huma}$ of the APF between centres instead of surfaces (notebook 02) |
# | `literal` | a collision step pays eq. 19-23 as written (progress + $\tau$ + safety), not $\tau$ alone (notebook 03) |
# | `window` | the GRU acts on the 4-state training window instead of carrying its memory through the episode |
# | `huber` | Huber (smooth L1) instead of squared TD error |
# | `lr3e-4` | Adam learning rate $3\cdot10^{-4}$ instead of $10^{-3}$ |
# | `updates2` | two gradient updates per batched step instead of one |
# | `window+lr3e-4`, `window+updates2` | the window memory with the best other factor of each scene |
# | `window8` | the window memory over 8 states instead of 4 (planned) |
#
# Each run picks `best.pt` on its own validation crowds *as it is tested* (tree search $w=2$, $d=5$,
# its memory), and is then scored on 200 held-out validation crowds no run chose on. Variants rank by
# pooled success (Wilson 95% interval), then by navigation time. The test crowds are not used. The
# full table, with every run's seeds, updates and wall time, is
# [`data/results/recipe_study.md`](../data/results/recipe_study.md), rebuilt from the shipped scores
# (`python -m mibe_lab.train.recipe_study --report`); below, the ranking alone.

# %%
# NBVAL_CHECK_OUTPUT
groups = recipe_study.load_scores()
for scene in ("general_dense", "dense"):
    summary = {v: recipe_study.summarize(g) for (sc, v), g in groups.items() if sc == scene}
    print(f"{scene}: variant, runs, pooled held-out success [95%], navigation time (s)")
    for v in recipe_study.rank(summary):
        r = summary[v]
        lo, hi = r["success_ci"]
        print(f"  {v:16s} {r['runs']}  {r['success']:.3f} [{lo:.3f}, {hi:.3f}]  {r['nav_time']:6.2f}")

# %% [markdown]
# **What it decided.** The cell below reads the ranking against the old recipe (`base`): which
# variants beat it on each scene, and the recipe the package uses since, which every shipped run of
# the campaign trained with.

# %%
# NBVAL_CHECK_OUTPUT
for scene in ("general_dense", "dense"):
    summary = {v: recipe_study.summarize(g) for (sc, v), g in groups.items() if sc == scene}
    base = summary["base"]["success"]
    better = [v for v in recipe_study.rank(summary) if summary[v]["success"] > base]
    print(f"{scene}: base {base:.3f}; above it: {', '.join(better) or 'none'}")
default = TrainConfig()
print(f"the package default: memory={default.memory!r}, updates_per_step={default.updates_per_step}")

# %% [markdown]
# The spread between seeds (the full table's per-seed column) is as large as most gaps between
# variants, so the ranking below the top is not settled; every variant stays a config switch
# (`--set`).

# %% [markdown]
# ## Did 10,000 episodes suffice?
# A method that is still improving when its budget ends would gain from longer training, and an
# equal budget would then favour whichever method learns fastest. `results.late_trend` asks each
# shipped run, on its validation crowds only: how did the mean of its last 5 validations differ
# from the 5 before? The cell prints which episodes those are. A run still learning shows a
# positive success change and a negative time change. The runs are the independent units, so the
# mean change over a scene's runs gets a t interval (`results.reading.late_trends`, with
# `stats.mean_interval`). A run with fewer than 10 validations (a short run of your own) is left out.
# The cell also prints the mean success of the last 5 validations: where it sits near 1, success
# has no room left to rise, and only the time can show a plateau.

# %%
# NBVAL_CHECK_OUTPUT
for scene in scenes:
    names = [n for n in campaign_names(scene) if len(training_log(scene, n)) >= 10]
    t = late_trends(scene)
    print(f"{scene}: {t['runs']} of {len(campaign_names(scene))} runs have 10 validations; for "
          f"{t['runs_with_these_windows']} of them the last 5 are episodes {t['last'][0]:,}-{t['last'][1]:,} "
          f"and the 5 before {t['before'][0]:,}-{t['before'][1]:,}")
    for key, unit in (("success_change", ""), ("time_change", " s")):
        mean, (low, high) = t[key]
        print(f"  {key:15s} {mean:+.3f} [{low:+.3f}, {high:+.3f}]{unit}")
    last = [float(r["success_rate"]) for n in names for r in training_log(scene, n)[-5:]]
    print(f"  mean validation success of the last 5 validations: {sum(last) / len(last):.3f}")

# %% [markdown]
# **What it says.** Read the printed intervals: where the success change and the time change both
# contain 0, validation is flat at the end of the runs, and training longer at this recipe would not
# by itself separate the methods. Where the last validations' mean success is near 1 (general_dense),
# success cannot show a plateau at all, and only the time speaks. What the shipped weights are is
# then decided by the best-validation rule. The runs of an earlier protocol, stopped by a wall-time
# budget, were the opposite case (many stopped before their tenth validation, still rising); they are
# why every run now trains the same number of episodes.

# %% [markdown]
# ## Summary
# * What the paper leaves open in MIBE-DRL's recipe was decided on validation crowds, one change at
#   a time, on two seeds each; the test crowds were never used.
# * Whether the budget sufficed is read from the end of each run's validation curve: the change of
#   its last 5 validations against the 5 before, with a t interval over the runs.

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
# # 16 · Train your own MIBE-DRL
#
# **What you will learn:** how to train a MIBE-DRL policy of your own in about ten minutes on a
# laptop, and how to judge it against the shipped one on crowds that neither run chose on.
# **Needs:** lessons 09 and 11. **Time:** about 15 minutes.
#
# Lesson 09 trained for a few hundred episodes, the shipped policies for 10,000.
# `mibe_lab.train.quick` keeps the method (the network of eq. 5-11, the reward of eq. 12-24, the tree
# search of eq. 25) and shortens only the schedule: fewer episodes, exploration decayed over half of
# them, frequent validations that keep the best checkpoint, and a wall-clock budget. The run resumes.

# %%
# %matplotlib inline
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from mibe_lab.exercises import check_kept_episode, solutions
from mibe_lab.train.quick import describe, judge, quick_config, train_quick, validations
from mibe_lab.viz.curves import plot_learning_curve

config = quick_config(seed=0)
t = config.train
print(f"{t.episodes} episodes at most, epsilon {t.epsilon_start} -> {t.epsilon_end} over "
      f"{t.epsilon_decay_episodes}, a validation every {t.eval_interval} on {t.val_episodes} crowds, "
      f"stop after {t.max_minutes:g} min")

# %% [markdown]
# ## Train
# About ten minutes (seconds in fast mode). The curve shows the episodes and the validations.

# %%
run = Path(tempfile.mkdtemp()) / "my_mibe"
summary = train_quick(run, config)
print(f"{summary['episodes']} episodes in {summary['wall_s'] / 60:.1f} min; "
      f"best validation success {summary['best_val_success']:.2f}")
fig, ax = plt.subplots(figsize=(7, 3.5))
plot_learning_curve(run, ax=ax, window=50)
plt.show()

# %% [markdown]
# ## Judge it on crowds neither run chose on
# Both runs chose `best.pt` on validation crowds of offset 0. `judge` plays both on the held-out
# validation crowds of the recipe study (lesson 17) and counts the crowds where they disagree.

# %%
verdict = judge(run)
print(describe(verdict))

# %% [markdown]
# With a hundred crowds the interval is wide; the paired counts say more than the two rates. A second
# seed (`quick_config(seed=1)`) shows how much of it was luck.
#
# ## Exercise: which validation did `best.pt` come from?
# Write `kept_episode(episodes, successes, nav_times)`: the episode of the validation the run keeps
# under `TrainConfig.checkpoint_select = "success_then_time"` (the highest success, then the shorter
# navigation time, the earlier one on an exact tie; the time is `inf` with no success). Then apply it
# to your run's `val_log.csv`.

# %%
def kept_episode(episodes, successes, nav_times):
    raise NotImplementedError  # your code here


passed = check_kept_episode(kept_episode)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.kept_episode`; the hidden cell checks it and
# applies it to your run.

# %% jupyter={"source_hidden": true}
assert check_kept_episode(solutions.kept_episode)
print("best.pt holds the validation of episode", solutions.kept_episode(*validations(run)))

# %% [markdown]
# ## Summary
# * `quick_config` is MIBE-DRL's recipe on a short schedule; `train_quick` trains it within a time
#   budget and keeps `best.pt`, chosen on the run's own validation crowds.
# * `judge` plays your policy and the shipped one on the same held-out crowds; read the paired counts
#   before the rates.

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
# # 12 · Ablation: what each inductive bias buys (Tables 3-4, Fig. 9)
#
# **What you will learn:** what each inductive bias (Network, Reward, Action) buys, why the direction reward slows the robot, and a variant of it chosen beyond the paper. **Needs:** lessons 03 and 11. **Time:** about 30 minutes.
#
# MIBE-DRL adds a model's inductive bias in three places. Each can be switched off on its own:
#
# | switch | on (MIBE-DRL) | off (ablation baseline) | config |
# |---|---|---|---|
# | **Network** | multi-interaction network: APG (eq. 5-6) + GRU (eq. 7-8) + GAT (eq. 9-11) | plain GAT over the robot and human states | `net.multi_interaction` |
# | **Reward** | eq. 24: APF direction reward (eq. 17) + position reward | eq. 23: the position reward alone | `reward.kind`: `mibe` / `mibe_position` |
# | **Action** | tree search over $Q$, $w = 2$, $d = 5$ (eq. 25) | greedy $\arg\max_a Q$ ($d = 1$) | `plan.enabled` |
#
# Network and Reward change what is trained, so they need four trained models per scene
# (`naming.ABLATIONS`: `mibe_plain_position`, `mibe_plain`, `mibe_position`, `mibe`); Action
# changes only how a trained model acts, so each model is evaluated both ways: all 8 combinations.
# The paper's cumulative rows are *baseline* (all off), *+Network*, *+Reward* (Network and Reward)
# and *+Action* (everything: MIBE-DRL).

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import torch
from IPython.display import Markdown, display

from mibe_lab import settings
from mibe_lab.evaluate import format_table
from mibe_lab.naming import ABLATIONS
from mibe_lab.results.claims import claims
from mibe_lab.results.files import ABLATION_FIELDS, read_episodes, read_table, results_dir
from mibe_lab.results.reading import cumulative_table
from mibe_lab.results.training_logs import training_log, training_summary
from mibe_lab.viz.curves import plot_logs
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.results_plot import ablation_explorer, ablation_view, plot_metric_bars

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

torch.set_num_threads(1)
print("fast mode:", settings.FAST)

# %% [markdown]
# ## Table 3: general dense
# Rows are `<network> (<acting>)`; the cumulative rows carry the paper's names.

# %%
# NBVAL_CHECK_OUTPUT
table3 = read_table("table3_ablation_general_dense")
display(Markdown(format_table(table3, extra=ABLATION_FIELDS)))

# %%
plot_metric_bars(table3, keys=("success_rate", "nav_time", "safe_rate"), title="Table 3, general dense")

# %% [markdown]
# ## Table 4: dense

# %%
# NBVAL_CHECK_OUTPUT
table4 = read_table("table4_ablation_dense")
display(Markdown(format_table(table4, extra=ABLATION_FIELDS)))

# %%
plot_metric_bars(table4, keys=("success_rate", "nav_time", "safe_rate"), title="Table 4, dense")

# %% [markdown]
# ## Over the training seeds
# Tables 3-4 above are the seed-0 models. Each of the four networks is trained with seeds 0, 1 and 2
# (`mibe_lab.train.plan.PLAN`). Below, the paper's four cumulative rows (baseline, +Network, +Reward,
# +Action) as mean ± sd over the seeds, both scenes; the full seed tables, with all eight switch
# combinations, pooled intervals and each run's budget, are
# [`table3_seeds_ablation_general_dense.md`](../data/results/table3_seeds_ablation_general_dense.md)
# and [`table4_seeds_ablation_dense.md`](../data/results/table4_seeds_ablation_dense.md).

# %%
# NBVAL_CHECK_OUTPUT
display(Markdown(cumulative_table(results_dir())))

# %% [markdown]
# ## The paper's ablation claims, checked
# The paper reports how much each cumulative step shortens the navigation time. Our gain is the
# mean paired difference of the two rows' navigation times on the test crowds both solved (seed k
# against seed k), with a bootstrap interval that resamples seeds, then crowds (with two or more
# seeds widened to the t interval over the seeds' means). A verdict on one
# training seed is marked *(1 seed)*: it compares two trained networks, and another seed may undo it.

# %%
# NBVAL_CHECK_OUTPUT
for c in claims():
    if "+" in c.claim:
        print(f"{c.claim}: paper {c.published} s, ours {c.ours} s -> {c.verdict}")

# %% [markdown]
# ## Fig. 9: without and with the inductive biases
# The same test case (0) in both scenes, the ablation baseline on the left and MIBE-DRL on the right,
# as drawn by `make reproduce` (`data/results/fig9_ablation.png`, shown by reference):
#
# ![Fig. 9: the ablation baseline and MIBE-DRL on test case 0 of both scenes](../data/results/fig9_ablation.png)

# %% [markdown]
# ## How the four networks trained
# Validation success of the four seed-0 ablation models per scene. Every run trains the same 10,000
# episodes with the same update ratio (notebook 09), so the curves compare at equal experience; the
# multi-interaction network (a GRU over 4-step windows) costs about twice the wall time of the plain
# GAT for it, and the printout gives each run's minutes (two runs side by side on 2 cores).

# %%
fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.6), sharey=True, layout="constrained")
for ax, scene in zip(axes, ("general_dense", "dense"), strict=False):
    for name, color in zip(ABLATIONS, ("tab:gray", "tab:orange", "tab:blue", "tab:red"), strict=False):
        val = training_log(scene, name, "val")
        if val:
            plot_logs([], val, ax, label=name, color=color)
    ax.set_title(scene)
plt.show()
for scene in ("general_dense", "dense"):
    for name in ABLATIONS:
        if training_log(scene, name, "val"):
            t = training_summary(scene, name)  # the shipped weights: best validation by the run's rule
            print(f"{scene:13s} {name:20s} {t['episodes']:6d} episodes in {t['wall_min']:4.1f} min; "
                  f"shipped weights from episode {t['best_episode']} (validation success {t['best_val_success']:.2f})")

# %% [markdown]
# ## Explore: toggle Network / Reward / Action
# `ablation_view(scene, network, reward, action, case)` loads the ablation model with those switches,
# runs one test episode live and draws it; with the table it also returns that combination's
# 500-episode row. `ablation_explorer` puts check boxes and a test-case slider around it; below the figure it prints
# the case's outcome and the table's row of the combination (all 500 test episodes, so that line
# changes with the switches, not with the case). The controls need a live kernel: until the cell has run, a line of text such as `VBox(children=(HBox(...` stands where the controls will be.

# %%
# NBVAL_CHECK_OUTPUT
fig, numbers = ablation_view("general_dense", network=False, reward=False, action=False, case=0, table=table3)
print({k: numbers[k] for k in ("name", "planning", "outcome", "time")})
print(f"its table row: success {numbers['row']['success_rate']:.3f} | nav. time {numbers['row']['nav_time']:.2f} s")

# %%
display(fig)

# %%
ablation_explorer("general_dense", table=table3)

# %% [markdown]
# ## Why the direction reward slows the robot
# The learner maximises the discounted return $\sum_k \bar\gamma^k r_k$. Eq. 17 charges the angle
# between the robot's motion and the APF resultant force (eq. 16), up to $\zeta = 0.1$ per step,
# *whatever the speed*: the whole progress reward of a full-speed step is
# $\vartheta \cdot 0.25$ m $= 0.025$. With the paper's constants the goal's attraction
# ($\delta d_g$, about 8 at the start of a route) dwarfs a human's repulsion at 1 m (about 0.67), so
# the force points almost straight at the goal. A sidestep around a person costs as much as a step
# of progress pays, while creeping along the force costs nothing. So the learner waits on the line
# to the goal instead of going around. The behaviour tables of every shipped run show it (mean ± sd
# over the three seeds, all 500 test crowds, `data/results/behaviour_<scene>.md`): compare MIBE-DRL
# with the same network trained with the position reward alone, and the plain GAT with and without
# the direction reward.

# %%
# NBVAL_CHECK_OUTPUT
from mibe_lab.results.files import results_dir
from mibe_lab.results.reading import diagnosis_table, direction_table

display(Markdown(diagnosis_table(results_dir(), "general_dense")))
display(Markdown(direction_table(results_dir())))

# %% [markdown]
# Where along the route the time goes: the mean speed by the share of the route covered, on the
# general dense test crowds that both seed-0 policies solved (`python -m mibe_lab.results.generated
# --figure` draws it):
#
# ![speed along the route](../data/results/fig_speed_along_route.png)
#
# The same split by reward term, on a few test episodes driven by different policies
# (`rewards.discounted_terms`): a policy that follows the APF force keeps the direction penalty
# small whatever its speed.

# %%
import numpy as np

from mibe_lab.config import RewardConfig, scenario_config
from mibe_lab.evaluate import run_episodes
from mibe_lab.inductive_bias.rewards import discounted_terms
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import make_policy

config = scenario_config("general_dense")
gamma_bar = 0.9 ** (config.time_step * config.v_pref)
n = settings.fast_or(50, 10)
print(f"{n} test episodes each; discounted return under the MIBE reward (eq. 24)")
print(f"{'policy':36s} {'direction':>9s} {'position':>9s} {'total':>7s} {'success':>7s} {'nav. time':>9s}")
for label, name, planning in (("ORCA", "orca", None), ("SG-DQN (its own reward)", "sg_dqn", None),
                              ("plain GAT, position reward", "mibe_plain_position", True),
                              ("plain GAT, direction + position", "mibe_plain", True),
                              ("MIBE-DRL", "mibe", True)):
    path = checkpoint_path("general_dense", name)
    if name != "orca" and not path.exists():
        continue
    kwargs = {} if name == "orca" else {"checkpoint": path, **({} if planning is None else {"planning": planning})}
    policy = make_policy("orca" if name == "orca" else "mibe" if name.startswith("mibe") else name, config, **kwargs)
    rec = run_episodes(policy, config, n, record=True, batch_size=25)
    sums = [discounted_terms(RewardConfig(), r, h, config.time_step, gamma_bar, timed_out=o == "timeout")
            for r, h, o in zip(rec.robot_path, rec.human_path, rec.outcome, strict=False)]
    mean = {k: np.mean([s[k] for s in sums]) for k in ("direction", "position", "total")}
    ok = rec.outcome == "success"
    print(f"{label:36s} {mean['direction']:9.3f} {mean['position']:9.3f} {mean['total']:7.3f} "
          f"{ok.mean():7.2f} {rec.time[ok].mean():9.2f}")

# %% [markdown]
# ## Beyond the paper: a direction reward chosen on validation crowds
# Variants of eq. 17 (a unit-size pull, lesson 02; progress along the field; a weaker $\zeta$),
# each trained on two seeds and ranked on held-out validation crowds by a rule fixed before the runs
# (`mibe_lab.train.direction_study`). The winner then trained with the campaign's protocol under its
# own name and met Tables 1-2's test crowds: its rows beside MIBE-DRL and SG-D3QN, paired seed by
# seed, and how it moves (`mibe_lab.results.extension`).

# %%
# NBVAL_CHECK_OUTPUT
from mibe_lab.results.extension import extension_markdown
from mibe_lab.train.direction_study import report

display(Markdown(report()))
display(Markdown(extension_markdown(results_dir())))

# %% [markdown]
# ## Reading the ablation
# * A component's effect is the difference between two rows that differ only in it; where the two
#   intervals overlap, 500 episodes cannot tell the rows apart, whatever the point estimates say.
# * Network and Reward are compared across separately trained models, so their differences also carry
#   the training noise of one run (notebook 11's seed table shows its size for the full method).
#   Action is compared on the *same* model, so its difference is the search alone.
# * With two or more seeds the paired interval is widened to the t interval over the seeds' means,
#   whose quantile is 12.7 for two seeds and 4.3 for three: a gain the seeds disagree on stays *not
#   resolved*, however narrow each seed's own interval is.
# * `data/results/comparison.md` discusses why our gains differ from the paper's.

# %% [markdown]
# ## Summary
# * Each inductive bias is a switch: Network (APG + GRU + GAT or plain GAT), Reward (eq. 24 or the
#   position reward alone) and Action (tree search or greedy); four trained models per scene, each
#   acting both ways, give all 8 combinations and the paper's cumulative rows.
# * A component's effect is the difference of two rows that differ only in it, read with the
#   intervals; Action compares one model with itself, Network and Reward also carry training noise.
# * Eq. 17 charges the heading whatever the speed, and with the paper's constants the APF force
#   barely bends around people: the direction reward teaches the robot to wait on the line to the
#   goal rather than to go around. The behaviour tables show it as lower speed, more slow steps and
#   less turning; the paired table shows what it costs in time on each seed, greedy and with tree
#   search.
#
# ## Exercises
# 1. **The effect of one switch, paired.** The ablation rows meet the same test crowds, so a switch's
#    effect is best read crowd by crowd. Write `paired_gain(with_switch, without_switch)` for two
#    runs' per-crowd successes (arrays of True/False on the same crowds): the mean of (success with)
#    minus (success without), and the numbers of crowds that only the run with the switch solved and
#    that only the run without it solved (`check_paired_gain` checks it). The solution applies it to
#    the shipped rows of tree search (Action) on the full network.
# 2. Find a test case where tree search changes the outcome of the baseline network
#    (`ablation_view(..., network=False, reward=False, action=...)` for cases 0-19).
# 3. Which switch changes the safety rate most in the dense scene, and is that difference larger
#    than the intervals?

# %%
from mibe_lab.exercises import check_paired_gain, solutions


def paired_gain(with_switch, without_switch):
    raise NotImplementedError  # your code here


passed = check_paired_gain(paired_gain)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.paired_gain`; the hidden cell below checks it with
# the same checker and applies it to the shipped general_dense episodes of the full network with
# tree search against the same runs acting greedily (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_paired_gain(solutions.paired_gain)
episodes = read_episodes("general_dense")
for seed_name in ("mibe", "mibe_seed1", "mibe_seed2"):
    runs = {"tree search": seed_name, "greedy": f"{seed_name} (greedy)"}  # the full network plans anyway
    won = {k: [e["outcome"] == "success" for e in episodes[label]] for k, label in runs.items()}
    gain, only_with, only_without = solutions.paired_gain(won["tree search"], won["greedy"])
    print(f"{seed_name}: tree search minus greedy {gain:+.3f} over {len(won['greedy'])} crowds; "
          f"solved only with it {only_with}, only without it {only_without}")

"""Learning curves: tidy rows (one per condition, seed and evaluation) -> curves.csv, every test
episode's return -> episodes.csv, curves.png (the mean over seeds with a 95 % bootstrap band) and
the run's summary table (run.summary: summary.csv, summary.md)."""
from __future__ import annotations

import os

import jax
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from envdesign_jax import stats
from envdesign_jax.run.conditions import condition_label
from envdesign_jax.run.files import replace_file
from envdesign_jax.run.summary import diverged_seeds, without_diverged, write_summary

METRIC_COLUMNS = ("env_steps", "test_return", "test_return_std", "test_length", "train_return",
                  "train_episodes", "critic_loss", "actor_loss")
# per-evaluation lists (one entry per test episode) kept in the rows, written to episodes.csv
EPISODE_KEYS = ("episode_returns", "episode_lengths")
BAND_LEVEL = 0.95


def metrics_to_rows(metrics: dict, seeds, conditions, extra: dict) -> list[dict]:
  """metrics: name -> [n_evals, n_cond, n_seeds] numpy (the episode metrics with a trailing
  [episodes] axis); returns tidy rows (the episode metrics as lists)."""
  rows = []
  n_evals = np.asarray(metrics["env_steps"]).shape[0]
  for e in range(n_evals):
    for i, c in enumerate(conditions):
      for j, s in enumerate(seeds):
        row = {**extra, "condition": condition_label(c), **c, "seed": int(s)}
        for k in METRIC_COLUMNS:
          v = np.asarray(metrics[k])[e, i, j]
          row[k] = int(v) if k == "env_steps" else float(v)
        for k in EPISODE_KEYS:
          if k in metrics:
            row[k] = np.asarray(metrics[k])[e, i, j].tolist()
        rows.append(row)
  return rows


def curves_frame(rows: list[dict]) -> pd.DataFrame:
  """curves.csv's frame: the rows without their per-episode lists."""
  return pd.DataFrame([{k: v for k, v in r.items() if k not in EPISODE_KEYS} for r in rows])


def episodes_frame(rows: list[dict]) -> pd.DataFrame:
  """episodes.csv's frame: one row per test episode (the run's columns, condition, seed,
  env_steps, episode, return, length); rows without episode lists (runs checkpointed before they
  were kept) are left out."""
  out = []
  drop = set(METRIC_COLUMNS) - {"env_steps"} | set(EPISODE_KEYS)
  for r in rows:
    if "episode_returns" not in r:
      continue
    base = {k: v for k, v in r.items() if k not in drop}
    for m, (ret, length) in enumerate(zip(r["episode_returns"], r["episode_lengths"])):
      out.append({**base, "episode": m, "return": float(ret), "length": int(length)})
  return pd.DataFrame(out)


def write_curves(run_dir: str, rows: list[dict], title: str = ""):
  """Writes curves.csv, episodes.csv, curves.png, summary.csv and summary.md; returns the curves
  frame. curves.csv, episodes.csv and curves.png are each written to a temporary file first and
  renamed over the old one, so that a write cut short (a full disk, a kill) leaves the previous
  file whole."""
  df = curves_frame(rows)
  if jax.process_index() == 0:               # one writer when a sweep spans several hosts
    replace_file(os.path.join(run_dir, "curves.csv"), lambda f: df.to_csv(f, index=False), "w")
    episodes = episodes_frame(rows)
    if len(episodes):
      replace_file(os.path.join(run_dir, "episodes.csv"),
               lambda f: episodes.to_csv(f, index=False), "w")
    replace_file(os.path.join(run_dir, "curves.png"), lambda f: plot_curves(df, f, title), "wb")
    write_summary(run_dir, df)
  return df


def plot_curves(df, path, title: str = ""):
  """curves.png: per condition the mean test return over seeds with its 95 % percentile-bootstrap
  band (stats.curve_band); with several conditions a second panel gives each one's interquartile
  mean of the seeds' final returns with its 95 % interval (stats.iqm_ci). A diverged seed's
  curve stops where it diverged; it is named in the legend and left out of the IQM (as in
  run.summary)."""
  finite = df[np.isfinite(df["test_return"])]          # a diverged run's NaN evaluations
  diverged = diverged_seeds(df)
  conds = list(dict.fromkeys(finite["condition"]))
  several = len(conds) > 1
  fig = Figure(figsize=(9.6 if several else 6.4, 4.2))   # no pyplot: the caller's backend is kept
  axes = fig.subplots(1, 2, width_ratios=(2.2, 1)) if several else [fig.subplots()]
  ax = axes[0]
  band = stats.curve_band(finite, level=BAND_LEVEL) if len(finite) else None
  for i, cond in enumerate(conds):
    b = band[band["condition"] == cond]
    bad = diverged.get(cond)
    note = f"; diverged: {' '.join(map(str, bad))}, not in the IQM" if bad else ""
    ax.plot(b["env_steps"], b["mean"], color=f"C{i}",
            label=f"{cond} ({int(b['n'].max())} seeds{note})")
    ax.fill_between(b["env_steps"], b["lo"], b["hi"], color=f"C{i}", alpha=0.25, linewidth=0)
  ax.set_xlabel("env steps")
  ax.set_ylabel("test return (mean of episodes)")
  ax.set_title(title or "TD3 test return: mean over seeds, 95 % bootstrap band", fontsize=10)
  ax.grid(alpha=0.3)
  ax.legend(fontsize=8)
  if several:
    finals = stats.per_seed_scores(without_diverged(df))
    ax2 = axes[1]
    for i, cond in enumerate(conds):
      x = finals.loc[finals["condition"] == cond, "final"].to_numpy()
      if not len(x):                                 # every seed of it diverged
        continue
      v, lo, hi = stats.iqm_ci(x, level=BAND_LEVEL)
      ax2.errorbar([v], [i], xerr=[[v - lo], [hi - v]], fmt="o", color=f"C{i}", capsize=3)
    ax2.set_yticks(range(len(conds)), conds, fontsize=8)
    ax2.set_ylim(len(conds) - 0.5, -0.5)
    ax2.set_xlabel("IQM of final return (95 % CI)")
    ax2.grid(alpha=0.3, axis="x")
  fig.tight_layout()
  fig.savefig(path, dpi=120, format="png")   # path: a file name or a binary file

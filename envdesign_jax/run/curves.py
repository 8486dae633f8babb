"""Learning curves: tidy rows (one per condition, seed and evaluation), curves.csv, curves.png."""
from __future__ import annotations

import os

import jax
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from envdesign_jax.run.conditions import condition_label

METRIC_COLUMNS = ("env_steps", "test_return", "test_return_std", "test_length", "train_return",
                  "train_episodes", "critic_loss", "actor_loss")


def metrics_to_rows(metrics: dict, seeds, conditions, extra: dict) -> list[dict]:
  """metrics: name -> [n_evals, n_cond, n_seeds] numpy; returns tidy rows."""
  rows = []
  n_evals = np.asarray(metrics["env_steps"]).shape[0]
  for e in range(n_evals):
    for i, c in enumerate(conditions):
      for j, s in enumerate(seeds):
        row = {**extra, "condition": condition_label(c), **c, "seed": int(s)}
        for k in METRIC_COLUMNS:
          v = np.asarray(metrics[k])[e, i, j]
          row[k] = int(v) if k == "env_steps" else float(v)
        rows.append(row)
  return rows


def write_curves(run_dir: str, rows: list[dict], title: str = ""):
  """Writes curves.csv and curves.png (mean +- std over seeds per condition), each to a
  temporary file first and renamed over the old one, so that a write cut short (a full disk, a
  kill) leaves the previous file whole."""
  df = pd.DataFrame(rows)
  if jax.process_index() == 0:               # one writer when a sweep spans several hosts
    _replace(os.path.join(run_dir, "curves.csv"), lambda f: df.to_csv(f, index=False), "w")
    _replace(os.path.join(run_dir, "curves.png"), lambda f: plot_curves(df, f, title), "wb")
  return df


def _replace(path: str, write, mode: str):
  """``write(file)`` into ``path + ".tmp"``, flushed to disk, then renamed onto ``path``; the
  temporary file is removed when the write fails."""
  tmp = path + ".tmp"
  try:
    text = dict(encoding="utf-8", newline="") if "b" not in mode else {}
    with open(tmp, mode, **text) as f:
      write(f)
      f.flush()
      os.fsync(f.fileno())
    os.replace(tmp, path)
  except BaseException:
    if os.path.exists(tmp):
      os.remove(tmp)
    raise


def plot_curves(df, path, title: str = ""):
  fig = Figure(figsize=(6.4, 4.2))       # no pyplot: the caller's backend is left alone
  ax = fig.subplots()
  for cond, g in df.groupby("condition", sort=False):
    s = g.groupby("env_steps")["test_return"].agg(["mean", "std", "count"]).reset_index()
    sd = s["std"].fillna(0.0)
    ax.plot(s["env_steps"], s["mean"], label=f"{cond} ({int(s['count'].max())} seeds)")
    ax.fill_between(s["env_steps"], s["mean"] - sd, s["mean"] + sd, alpha=0.25)
  ax.set_xlabel("env steps")
  ax.set_ylabel("test return (mean of episodes)")
  ax.set_title(title or "TD3 test return, mean \u00b1 std over seeds")
  ax.grid(alpha=0.3)
  ax.legend(fontsize=8)
  fig.tight_layout()
  fig.savefig(path, dpi=120, format="png")   # path: a file name or a binary file

"""The ISD generalisation table: for every test kappa, the policy trained at that kappa
("matching ISD") against the policy trained at kappa = 0 ("narrow ISD"), both tested on it."""
from __future__ import annotations

import pandas as pd

from envdesign_jax import stats
from envdesign_jax.stats import LEVEL, format_ci


def _cell(values) -> str:
  m, lo, hi = stats.bootstrap_ci(values, level=LEVEL)
  return format_ci(m, lo, hi)


def matching_vs_narrow(df: pd.DataFrame, narrow: float = 0.0) -> pd.DataFrame:
  """Rows robot, test_value, seed, matching, narrow (test returns of the same seed)."""
  rows = []
  for robot, g in df.groupby("robot", sort=False):
    for v in sorted(g.test_value.unique()):
      at = g[g.test_value == v]
      match = at[at.train_value == v].set_index("seed").test_return
      base = at[at.train_value == narrow].set_index("seed").test_return
      for seed in sorted(set(match.index) & set(base.index)):
        rows.append({"robot": robot, "test_value": v, "seed": seed,
                     "matching": float(match[seed]), "narrow": float(base[seed])})
  return pd.DataFrame(rows, columns=["robot", "test_value", "seed", "matching", "narrow"])


def generalisation_markdown(df: pd.DataFrame) -> str:
  """Per robot: test kappa | matching ISD | narrow ISD | matching - narrow (paired by seed),
  each the mean over seeds [95 % bootstrap CI]; then every trained kappa x test kappa."""
  if df is None or df.empty:
    return ""
  pairs = matching_vs_narrow(df)
  out = [f"Test return of the final policies (mean over seeds [{LEVEL:.0%} CI]), each tested "
         "on the test kappa's initial states; matching = trained at the test kappa, narrow = "
         "trained at kappa = 0.", ""]
  for robot, g in pairs.groupby("robot", sort=False):
    out += [f"### {robot}", "", "| test kappa | matching ISD | narrow ISD (kappa = 0) | "
            "matching - narrow |", "|---:|---:|---:|---:|"]
    for v, h in g.groupby("test_value"):
      out.append(f"| {v:g} | {_cell(h.matching)} | {_cell(h.narrow)} | "
                 f"{_cell(h.matching - h.narrow)} |")
    full = df[df.robot == robot].groupby(["train_value", "test_value"]).test_return.mean()
    tests = sorted(df[df.robot == robot].test_value.unique())
    out += ["", "Every trained kappa (rows) x test kappa (columns), mean over seeds:", "",
            "| trained \\ tested | " + " | ".join(f"{v:g}" for v in tests) + " |",
            "|---|" + "---:|" * len(tests)]
    for tv in sorted(df[df.robot == robot].train_value.unique()):
      out.append(f"| {tv:g} | " + " | ".join(f"{full.get((tv, v), float('nan')):.1f}"
                                             for v in tests) + " |")
    out.append("")
  return "\n".join(out) + "\n"


def generalisation_lines(df: pd.DataFrame, min_seeds: int = 3) -> list[str]:
  """One STUDY.md line per robot and test kappa > 0: the matching policy against the kappa = 0
  policy on that kappa's initial states (per-seed difference, its bootstrap CI)."""
  if df is None or df.empty:
    return []
  lines = []
  pairs = matching_vs_narrow(df)
  for (robot, v), g in pairs.groupby(["robot", "test_value"], sort=False):
    if v == 0:
      continue
    d = (g.matching - g.narrow).to_numpy()
    m, lo, hi = stats.bootstrap_ci(d, level=LEVEL)
    if len(d) < min_seeds:
      word = "too few seeds to tell a direction"
    else:
      word = ("the matching policy scores higher" if lo > 0 else
              "the narrow (kappa = 0) policy scores higher" if hi < 0 else "no clear difference")
    lines.append(f"{robot}: tested at kappa = {v:g}, trained at it vs trained at kappa = 0: "
                 f"{word} ({m:+.1f}, {LEVEL:.0%} CI {lo:+.1f} to {hi:+.1f}); {len(d)} seeds")
  return lines

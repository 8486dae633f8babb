"""Cross-tests of a section's fixed-value policies: every policy trained at one value of a factor
tested on every value of it (the ISD generalisation table: kappa; the torque-limits section:
lambda). Two comparisons, each paired by seed against the policy trained at the section's
reference value:
- matching: at each test value, the policy trained at it against the reference-trained one
  (ISD: "matching ISD" vs "narrow ISD", the paper's columns);
- at the reference: each trained value's policy tested at the reference value against the
  reference-trained one (torque limits: a policy trained on a stronger or weaker robot, run on
  the original robot)."""
from __future__ import annotations

import dataclasses

import pandas as pd

from envdesign_jax import stats
from envdesign_jax.stats import LEVEL, format_ci

COMPARISONS = ("matching", "at_reference")


@dataclasses.dataclass(frozen=True)
class CrossTest:
  """A section's cross-test: its conditions that set ``factor`` (a traced env factor) are each
  tested on every such condition's value; ``symbol`` names the factor in tables and lines,
  ``reference`` is the value the others are compared with, ``reference_name`` the reference
  policy in prose, ``lines`` the comparisons written to STUDY.md (COMPARISONS)."""

  factor: str
  symbol: str
  reference: float
  reference_name: str
  lines: tuple[str, ...] = ("matching",)

  def __post_init__(self):
    bad = [x for x in self.lines if x not in COMPARISONS]
    if bad:
      raise ValueError(f"unknown cross-test comparison(s) {bad}; allowed: {list(COMPARISONS)}")


ISD = CrossTest("kappa", "kappa", 0.0, "narrow (kappa = 0)")


def _cell(values) -> str:
  m, lo, hi = stats.bootstrap_ci(values, level=LEVEL)
  return format_ci(m, lo, hi)


def _pairs(df: pd.DataFrame, ref: float, by_test: bool) -> pd.DataFrame:
  """by_test: rows robot, value (the test value), seed, policy (trained at it), reference
  (trained at ref), all tested at value. Else: rows robot, value (the trained value), seed,
  policy (trained at it), reference (trained at ref), all tested at ref."""
  rows = []
  for robot, g in df.groupby("robot", sort=False):
    values = sorted((g.test_value if by_test else g.train_value).unique())
    for v in values:
      at = g[g.test_value == (v if by_test else ref)]
      mine = at[at.train_value == v].set_index("seed").test_return
      base = at[at.train_value == ref].set_index("seed").test_return
      for seed in sorted(set(mine.index) & set(base.index)):
        rows.append({"robot": robot, "value": v, "seed": seed,
                     "policy": float(mine[seed]), "reference": float(base[seed])})
  return pd.DataFrame(rows, columns=["robot", "value", "seed", "policy", "reference"])


def matching_vs_reference(df: pd.DataFrame, ref: float = 0.0) -> pd.DataFrame:
  """Rows robot, value (test value), seed, policy (trained at the test value), reference."""
  return _pairs(df, ref, by_test=True)


def at_reference(df: pd.DataFrame, ref: float) -> pd.DataFrame:
  """Rows robot, value (trained value), seed, policy (trained at value), reference; both tested
  at ``ref``."""
  return _pairs(df, ref, by_test=False)


def generalisation_markdown(df: pd.DataFrame, cross: CrossTest = ISD) -> str:
  """Per robot: the matching table (test value | matching | reference-trained | difference), the
  at-the-reference table (trained value | tested at the reference | reference-trained |
  difference), each the mean over seeds [95 % bootstrap CI] of seed-paired returns; then every
  trained value x test value."""
  if df is None or df.empty:
    return ""
  k, ref, name = cross.symbol, cross.reference, cross.reference_name
  out = [f"Test return of the final policies (mean over seeds [{LEVEL:.0%} CI]), each tested on "
         f"the test {k}; matching = trained at the test {k}, {name} = trained at {k} = "
         f"{ref:g}; differences paired by seed.", ""]
  match, at_ref = matching_vs_reference(df, ref), at_reference(df, ref)
  for robot in df.robot.unique():
    out += [f"### {robot}", ""]
    if not (df[df.robot == robot].train_value == ref).any():
      trained = ", ".join(f"{v:g}" for v in sorted(df[df.robot == robot].train_value.unique()))
      out += [f"No policy trained at {k} = {ref:g} was tested here (only {k} = {trained}), so "
              f"there is nothing to pair by seed: the tables against the {name} policy are left "
              "out."]
    else:
      out += [f"| test {k} | matching | {name} | matching - {name} |", "|---:|---:|---:|---:|"]
      for v, h in match[match.robot == robot].groupby("value"):
        out.append(f"| {v:g} | {_cell(h.policy)} | {_cell(h.reference)} | "
                   f"{_cell(h.policy - h.reference)} |")
      out += ["", f"Tested at {k} = {ref:g}:", "",
              f"| trained {k} | its policy | {name} | difference |", "|---:|---:|---:|---:|"]
      for v, h in at_ref[at_ref.robot == robot].groupby("value"):
        out.append(f"| {v:g} | {_cell(h.policy)} | {_cell(h.reference)} | "
                   f"{_cell(h.policy - h.reference)} |")
    full = df[df.robot == robot].groupby(["train_value", "test_value"]).test_return.mean()
    tests = sorted(df[df.robot == robot].test_value.unique())
    out += ["", f"Every trained {k} (rows) x test {k} (columns), mean over seeds:", "",
            "| trained \\ tested | " + " | ".join(f"{v:g}" for v in tests) + " |",
            "|---|" + "---:|" * len(tests)]
    for tv in sorted(df[df.robot == robot].train_value.unique()):
      out.append(f"| {tv:g} | " + " | ".join(f"{full.get((tv, v), float('nan')):.1f}"
                                             for v in tests) + " |")
    out.append("")
  return "\n".join(out) + "\n"


def _line(d, min_seeds: int, mine: str, theirs: str) -> str:
  m, lo, hi = stats.bootstrap_ci(d, level=LEVEL)
  if len(d) < min_seeds:
    word = "too few seeds to tell a direction"
  else:
    word = (f"{mine} scores higher" if lo > 0 else f"{theirs} scores higher" if hi < 0
            else "no clear difference")
  return f"{word} ({m:+.1f}, {LEVEL:.0%} CI {lo:+.1f} to {hi:+.1f}); {len(d)} seeds"


def generalisation_lines(df: pd.DataFrame, cross: CrossTest = ISD,
                         min_seeds: int = 3) -> list[str]:
  """STUDY.md lines, per robot and value other than the reference, of the comparisons named in
  ``cross.lines``: the per-seed difference and its bootstrap CI."""
  if df is None or df.empty:
    return []
  k, ref, name = cross.symbol, cross.reference, cross.reference_name
  lines = []
  if "matching" in cross.lines:
    for (robot, v), g in matching_vs_reference(df, ref).groupby(["robot", "value"], sort=False):
      if v != ref:
        lines.append(f"{robot}: tested at {k} = {v:g}, trained at it vs trained at {k} = "
                     f"{ref:g}: " + _line((g.policy - g.reference).to_numpy(), min_seeds,
                                          "the matching policy", f"the {name} policy"))
  if "at_reference" in cross.lines:
    for (robot, v), g in at_reference(df, ref).groupby(["robot", "value"], sort=False):
      if v != ref:
        lines.append(f"{robot}: tested at {k} = {ref:g}, trained at {k} = {v:g} vs trained at "
                     f"{k} = {ref:g}: " + _line((g.policy - g.reference).to_numpy(), min_seeds,
                                                f"the {k} = {v:g} policy", f"the {name} policy"))
  return lines

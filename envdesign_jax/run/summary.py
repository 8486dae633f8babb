"""A run folder's summary table: per condition the final test return and the AUC (mean return
over training) averaged over seeds with 95 % percentile-bootstrap intervals, and the interquartile
mean (IQM) of the seeds' final returns with its stratified-bootstrap interval (envdesign_jax.stats).

    python -m envdesign_jax.run.summary RUN_DIR [RUN_DIR ...]

rewrites summary.csv and summary.md of each folder from its curves.csv; given several folders of
one robot (e.g. replicate runs) it also prints the IQM over seeds x folders per condition (the
folders as tasks). Folders of different robots are refused: their raw returns have different
scales, so pooling them would weigh the robots by their return scale.
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import pandas as pd

from envdesign_jax import stats
from envdesign_jax.stats import LAST, LEVEL, format_ci

N_BOOT = 10000
TABLE_COLUMNS = ["condition", "n_seeds", "final", "final_lo", "final_hi", "auc", "auc_lo", "auc_hi",
                 "iqm_final", "iqm_final_lo", "iqm_final_hi"]


def iqm_table(curves_df, *, by=("condition",), task: str | None = None, last=LAST, level=LEVEL,
              n_boot=N_BOOT, seed=0) -> pd.DataFrame:
  """Per (by...): the IQM of the seeds' final returns (stats.per_seed_scores) over runs x tasks
  (``task``: a column such as "robot"; the runs are the seeds present in every task) and its
  stratified-bootstrap interval: by + n_runs, n_tasks, iqm, iqm_lo, iqm_hi. Raw returns of
  different robots have different scales: normalise them first if the robots are the tasks."""
  by = list(by)
  tasks = [task] if task else []
  scores = stats.per_seed_scores(curves_df, last=last, by=by + tasks)
  rows = []
  for key, g in scores.groupby(by, sort=False):
    m = g.pivot_table(index="seed", columns=tasks, values="final") if tasks else \
        g.set_index("seed")[["final"]]
    m = m.dropna()
    if m.empty:
      raise ValueError(f"{dict(zip(by, key))}: no seed is present in every {task}")
    v, lo, hi = stats.iqm_ci(m.to_numpy(), level=level, n_boot=n_boot, seed=seed)
    rows.append({**dict(zip(by, key)), "n_runs": m.shape[0], "n_tasks": m.shape[1], "iqm": v,
                 "iqm_lo": lo, "iqm_hi": hi})
  return pd.DataFrame(rows)


def diverged_seeds(curves_df) -> dict:
  """{condition: [seed, ...]}: the seeds with a non-finite test return (training diverged)."""
  bad = curves_df[~np.isfinite(curves_df["test_return"])]
  return {c: sorted(set(g["seed"].astype(int))) for c, g in bad.groupby("condition", sort=False)}


def without_diverged(curves_df) -> pd.DataFrame:
  """``curves_df`` without the diverged seeds' rows: their evaluations from before they diverged
  would score them better than they ended."""
  bad = {(c, s) for c, seeds in diverged_seeds(curves_df).items() for s in seeds}
  keep = [(c, int(s)) not in bad for c, s in zip(curves_df["condition"], curves_df["seed"])]
  return curves_df[np.asarray(keep, bool)] if bad else curves_df


def run_summary(curves_df, *, last=LAST, level=LEVEL, n_boot=N_BOOT) -> pd.DataFrame:
  """summary.csv's frame: stats.summary_table (final, AUC and their intervals) per condition,
  with the IQM of the final returns (iqm_final, iqm_final_lo, iqm_final_hi), the env steps of
  the last finite evaluation and diverged_seeds (space-separated), which are left out of the
  rest (a condition whose seeds all diverged: n_seeds 0, no scores)."""
  df = without_diverged(curves_df)
  conds = pd.DataFrame({"condition": list(dict.fromkeys(curves_df["condition"]))})
  tab = stats.summary_table(df, last=last, level=level, n_boot=n_boot)
  if len(df):
    iq = iqm_table(df, last=last, level=level, n_boot=n_boot).rename(
        columns={"iqm": "iqm_final", "iqm_lo": "iqm_final_lo", "iqm_hi": "iqm_final_hi"})
    tab = tab.merge(iq[["condition", "iqm_final", "iqm_final_lo", "iqm_final_hi"]],
                    on="condition")
  tab = conds.merge(tab.reindex(columns=TABLE_COLUMNS), on="condition", how="left")
  tab["n_seeds"] = tab["n_seeds"].fillna(0).astype(int)
  finite = curves_df[np.isfinite(curves_df["test_return"])]
  last_steps = finite.groupby("condition", sort=False)["env_steps"].max()
  div = diverged_seeds(curves_df)
  return tab.assign(env_steps=tab["condition"].map(last_steps),
                    diverged_seeds=[" ".join(map(str, div.get(c, []))) for c in tab["condition"]])


def summary_markdown(tab: pd.DataFrame, title: str, last=LAST, level=LEVEL, n_boot=N_BOOT) -> str:
  pct = f"{100 * level:g} %"
  lines = [f"# {title}", "",
           f"final: the mean of a seed's last {last} evaluations; AUC: the seed's mean test return "
           "over training (trapezoid over env steps / span); IQM: the interquartile mean of the "
           f"seeds' final returns. [lo, hi]: {pct} percentile-bootstrap interval over seeds "
           f"({n_boot} resamples; the IQM's stratified). Test return: the mean of the "
           "evaluation's test episodes (each episode: episodes.csv). Diverged seeds (a "
           "non-finite test return) are listed and left out of seeds, final, AUC and IQM: their "
           "evaluations from before they diverged would score them better than they ended. Made "
           "by envdesign_jax.run.summary from curves.csv.", "",
           "| condition | seeds | env steps | final | AUC | IQM final | diverged seeds |",
           "|---|---:|---:|---:|---:|---:|---|"]
  for _, r in tab.iterrows():
    lines.append(f"| {r['condition']} | {r['n_seeds']} | {r['env_steps']} | "
                 f"{format_ci(r['final'], r['final_lo'], r['final_hi'])} | "
                 f"{format_ci(r['auc'], r['auc_lo'], r['auc_hi'])} | "
                 f"{format_ci(r['iqm_final'], r['iqm_final_lo'], r['iqm_final_hi'])} | "
                 f"{r['diverged_seeds'] or '-'} |")
  return "\n".join(lines) + "\n"


def write_summary(run_dir: str, curves_df) -> pd.DataFrame | None:
  """summary.csv and summary.md beside curves.csv (nothing while no evaluation is finite)."""
  if not np.isfinite(curves_df["test_return"]).any():
    return None
  tab = run_summary(curves_df)
  tab.to_csv(os.path.join(run_dir, "summary.csv"), index=False)
  robot = curves_df["robot"].iloc[0] if "robot" in curves_df else os.path.basename(run_dir)
  with open(os.path.join(run_dir, "summary.md"), "w") as f:
    f.write(summary_markdown(tab, f"{robot}: TD3 test return over seeds"))
  return tab


def main(argv=None) -> int:
  p = argparse.ArgumentParser(prog="python -m envdesign_jax.run.summary",
                              description=__doc__.split("\n\n")[0])
  p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
  a = p.parse_args(argv)
  dfs = {}
  for d in a.run_dirs:
    path = os.path.join(d, "curves.csv")
    if not os.path.isfile(path):
      p.error(f"{d}: no curves.csv (not a run folder)")
    dfs[d] = pd.read_csv(path)
  robots = {d: sorted(set(df["robot"])) for d, df in dfs.items() if "robot" in df}
  if len(dfs) > 1 and len({r for rs in robots.values() for r in rs}) > 1:
    p.error(f"the folders hold different robots ({robots}): the IQM over folders would pool raw "
            "returns of different scales; give folders of one robot")
  frames = []
  for d, df in dfs.items():
    write_summary(d, df)
    print(open(os.path.join(d, "summary.md")).read())
    frames.append(without_diverged(df).assign(folder=d))
  if len(frames) > 1:
    both = pd.concat(frames, ignore_index=True)
    print(iqm_table(both, task="folder").to_string(index=False))
  return 0


if __name__ == "__main__":
  sys.exit(main())

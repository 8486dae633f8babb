"""Statistics over seeds for learning curves: percentile-bootstrap intervals, the interquartile mean
(IQM) with a stratified bootstrap (Agarwal et al. 2021, "Deep RL at the Edge of the Statistical
Precipice"), per-seed final return and AUC, a summary table and a curve band. numpy and pandas only.

curves_df is the tidy frame of envdesign_jax/run/curves.py: one row per (condition, seed,
evaluation) with columns condition, seed, env_steps, test_return, ...
"""
from __future__ import annotations

import numpy as np
import pandas as pd

# the tables' conventions (run summaries, the study): a seed's final return is the mean of its
# last LAST evaluations; intervals are LEVEL percentile-bootstrap intervals
LAST = 3
LEVEL = 0.95


def format_ci(m: float, lo: float, hi: float, digits: int = 1) -> str:
  """``m [lo, hi]`` with ``digits`` decimals (a mean and its interval in a markdown table)."""
  return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _check_level(level: float):
  if not 0.0 < level < 1.0:
    raise ValueError(f"level={level!r}: a confidence level must lie strictly between 0 and 1")


def _check_n_boot(n_boot: int):
  if int(n_boot) != n_boot or n_boot < 1:
    raise ValueError(f"n_boot={n_boot!r}: the number of bootstrap resamples must be an "
                     "integer >= 1")


def _finite(values, name: str, ndim: tuple[int, ...]) -> np.ndarray:
  x = np.asarray(values, dtype=np.float64)
  if x.ndim not in ndim:
    raise ValueError(f"{name} has shape {x.shape}: expected {' or '.join(f'{d}-D' for d in ndim)}")
  if x.size == 0:
    raise ValueError(f"{name} is empty: at least one value is needed")
  if not np.all(np.isfinite(x)):
    raise ValueError(f"{name} holds NaN or inf at flat index "
                     f"{int(np.flatnonzero(~np.isfinite(x))[0])}: only finite values are allowed")
  return x


def _interval(dist: np.ndarray, level: float) -> tuple[float, float]:
  a = (1.0 - level) / 2.0
  lo, hi = np.percentile(dist, [100.0 * a, 100.0 * (1.0 - a)])
  return float(lo), float(hi)


def bootstrap_ci(values, *, level=0.95, n_boot=10000, seed=0) -> tuple[float, float, float]:
  """(mean, lo, hi): the sample mean over seeds and its percentile-bootstrap interval at `level`
  (n_boot resamples of the seeds with replacement, the interval's ends the (1-level)/2 and
  (1+level)/2 percentiles of the resampled means)."""
  x = _finite(values, "values", (1,))
  _check_level(level)
  _check_n_boot(n_boot)
  rng = np.random.default_rng(seed)
  idx = rng.integers(0, x.size, size=(int(n_boot), x.size))
  lo, hi = _interval(x[idx].mean(axis=1), level)
  return float(x.mean()), lo, hi


def _iqm_weights(n: int) -> np.ndarray:
  """Weights of the n sorted values in the interquartile mean: value i covers [i, i+1) of [0, n);
  its weight is the part of that cell inside [n/4, 3n/4] (partial at the two ends when 4 does not
  divide n), divided by n/2."""
  i = np.arange(n, dtype=np.float64)
  overlap = np.clip(np.minimum(i + 1.0, 0.75 * n) - np.maximum(i, 0.25 * n), 0.0, 1.0)
  return overlap / (0.5 * n)


def iqm(values) -> float:
  """The interquartile mean of all values (any shape, flattened): the mean of the middle 50 % of the
  sorted values. When 4 divides n it is the mean after dropping n/4 at each end (scipy's
  trim_mean(x, 0.25), what rliable computes); otherwise the values straddling the quartiles count
  with the fraction of them that lies inside (e.g. n=9: 2.25 dropped at each end, the 3rd and 7th
  values weighted 0.75, divided by 4.5)."""
  x = np.sort(_finite(values, "values", (1, 2)).ravel())
  return float(x @ _iqm_weights(x.size))


def iqm_ci(scores, *, level=0.95, n_boot=10000, seed=0) -> tuple[float, float, float]:
  """(iqm, lo, hi) of scores [n_runs] or [n_runs, n_tasks]: the IQM over all scores and its
  percentile interval from a stratified bootstrap (runs resampled with replacement within each task,
  independently across tasks; the IQM taken over the whole resampled matrix)."""
  s = _finite(scores, "scores", (1, 2))
  _check_level(level)
  _check_n_boot(n_boot)
  if s.ndim == 1:
    s = s[:, None]
  n_runs, n_tasks = s.shape
  rng = np.random.default_rng(seed)
  w = _iqm_weights(n_runs * n_tasks)
  dist = np.empty(int(n_boot))
  chunk = max(1, 2_000_000 // (n_runs * n_tasks))     # bounds the memory of one resample block
  for b0 in range(0, int(n_boot), chunk):
    b = min(chunk, int(n_boot) - b0)
    idx = rng.integers(0, n_runs, size=(b, n_runs, n_tasks))
    res = np.take_along_axis(np.broadcast_to(s, (b, n_runs, n_tasks)), idx, axis=1)
    dist[b0:b0 + b] = np.sort(res.reshape(b, -1), axis=1) @ w
  lo, hi = _interval(dist, level)
  return iqm(s), lo, hi


def _check_columns(df: pd.DataFrame, cols):
  missing = [c for c in cols if c not in df.columns]
  if missing:
    raise ValueError(f"curves_df lacks column(s) {missing}: it has {list(df.columns)}")


def per_seed_scores(curves_df, *, last=3, value="test_return", by=("condition",)) -> pd.DataFrame:
  """One row per (by..., seed): final = the mean of the seed's last `last` evaluations of `value`;
  auc = the trapezoid of value over env_steps divided by the env_steps span (the run's mean
  return over training; the value itself when the seed has a single evaluation)."""
  by = list(by)
  if int(last) != last or last < 1:
    raise ValueError(f"last={last!r}: the number of final evaluations must be an integer >= 1")
  _check_columns(curves_df, by + ["seed", "env_steps", value])
  rows = []
  for key, g in curves_df.groupby(by + ["seed"], sort=False):
    g = g.sort_values("env_steps")
    x = g["env_steps"].to_numpy(np.float64)
    y = _finite(g[value].to_numpy(), f"{value} of {dict(zip(by + ['seed'], key))}", (1,))
    span = x[-1] - x[0]
    auc = float(np.trapezoid(y, x) / span) if span > 0 else float(y[0])
    rows.append({**dict(zip(by + ["seed"], key)), "final": float(y[-int(last):].mean()),
                 "auc": auc})
  return pd.DataFrame(rows, columns=by + ["seed", "final", "auc"])


def summary_table(curves_df, *, by=("condition",), last=3, level=0.95, n_boot=10000,
                  seed=0) -> pd.DataFrame:
  """One row per (by...): n_seeds, the mean over seeds of final and auc (per_seed_scores) and
  their percentile-bootstrap intervals (final_lo, final_hi, auc_lo, auc_hi)."""
  by = list(by)
  scores = per_seed_scores(curves_df, last=last, by=by)
  rows = []
  for key, g in scores.groupby(by, sort=False):
    key = key if isinstance(key, tuple) else (key,)
    row = {**dict(zip(by, key)), "n_seeds": len(g)}
    for m in ("final", "auc"):
      row[m], row[f"{m}_lo"], row[f"{m}_hi"] = bootstrap_ci(g[m].to_numpy(), level=level,
                                                            n_boot=n_boot, seed=seed)
    rows.append(row)
  return pd.DataFrame(rows, columns=by + ["n_seeds", "final", "final_lo", "final_hi",
                                          "auc", "auc_lo", "auc_hi"])


def curve_band(curves_df, *, by=("condition",), level=0.95, n_boot=2000, seed=0) -> pd.DataFrame:
  """One row per (by..., env_steps): the mean test_return over seeds, its percentile-bootstrap
  interval (lo, hi) and the number of seeds n."""
  by = list(by)
  _check_columns(curves_df, by + ["env_steps", "test_return"])
  rows = []
  for key, gc in curves_df.groupby(by, sort=False):           # conditions in order of appearance
    for steps, g in gc.groupby("env_steps", sort=True):
      mean, lo, hi = bootstrap_ci(g["test_return"].to_numpy(), level=level, n_boot=n_boot,
                                  seed=seed)
      rows.append({**dict(zip(by, key)), "env_steps": steps, "mean": mean, "lo": lo, "hi": hi,
                   "n": len(g)})
  return pd.DataFrame(rows, columns=by + ["env_steps", "mean", "lo", "hi", "n"])

"""envdesign_jax.stats against hand computations and exactly enumerated bootstrap distributions."""
import itertools

import numpy as np
import pandas as pd
import pytest

from envdesign_jax import stats


def _exact_quantiles(outcomes, level):
  """The (1-level)/2 and (1+level)/2 quantiles of a finite equally-likely distribution, and the
  smallest distance of its cdf to those probabilities (a Monte-Carlo percentile lands on the exact
  quantile when that margin is large against the sampling error of the cdf)."""
  v, counts = np.unique(np.round(np.asarray(outcomes, np.float64), 12), return_counts=True)
  cdf = np.cumsum(counts) / counts.sum()
  a = (1 - level) / 2
  q = [v[np.searchsorted(cdf, p)] for p in (a, 1 - a)]
  margin = min(np.abs(cdf - p).min() for p in (a, 1 - a))
  return q, margin


@pytest.mark.parametrize("level", [0.95, 0.8])
def test_bootstrap_ci_matches_the_enumerated_distribution(level):
  x = np.array([0.0, 0.0, 0.0, 1.0])
  means = [np.mean(x[list(i)]) for i in itertools.product(range(4), repeat=4)]   # all 256 resamples
  (qlo, qhi), margin = _exact_quantiles(means, level)
  assert margin > 0.01                     # 10000 resamples: cdf error ~0.002
  mean, lo, hi = stats.bootstrap_ci(x, level=level, n_boot=10000, seed=3)
  assert mean == 0.25
  assert (lo, hi) == (qlo, qhi)
  # By hand: the resampled mean is k/4 with k ~ Binomial(4, 1/4); P(k<=2) = 243/256 = 0.949 < 0.975.
  assert (qlo, qhi) == ((0.0, 0.75) if level == 0.95 else (0.0, 0.5))


def test_bootstrap_ci_one_value_and_seeding():
  assert stats.bootstrap_ci([2.5]) == (2.5, 2.5, 2.5)
  a = stats.bootstrap_ci([1.0, 4.0, 2.0], seed=1, n_boot=500)
  assert a == stats.bootstrap_ci([1.0, 4.0, 2.0], seed=1, n_boot=500)
  assert a[1] <= a[0] <= a[2]


@pytest.mark.parametrize("bad,msg", [([], "empty"), ([1.0, np.nan], "NaN"),
                                     ([[1.0, 2.0]], "1-D")])
def test_bootstrap_ci_rejects_bad_values(bad, msg):
  with pytest.raises(ValueError, match=msg):
    stats.bootstrap_ci(bad)


def test_bootstrap_ci_rejects_bad_level():
  with pytest.raises(ValueError, match="level=1.5"):
    stats.bootstrap_ci([1.0, 2.0], level=1.5)


def test_iqm_by_hand():
  assert stats.iqm(np.arange(1, 9)) == pytest.approx((3 + 4 + 5 + 6) / 4)    # 4.5
  assert stats.iqm(np.arange(8, 0, -1)) == pytest.approx(4.5)    # order does not matter
  # n = 9 (Wikipedia's "interquartile mean" example): 2.25 values cut at each end.
  x = [1, 3, 5, 7, 9, 11, 13, 15, 17]
  assert stats.iqm(x) == pytest.approx((0.75 * 5 + 7 + 9 + 11 + 0.75 * 13) / 4.5)   # 9.0
  # n = 6: 1.5 cut at each end: half of the 2nd and 5th values, all of the 3rd and 4th, over 3.
  assert stats.iqm([0, 10, 20, 30, 40, 1000]) == pytest.approx((5 + 20 + 30 + 20) / 3)
  assert stats.iqm([7.0]) == 7.0
  assert stats.iqm([[1, 2], [3, 4], [5, 6], [7, 8]]) == pytest.approx(4.5)    # flattened


def test_iqm_equals_scipy_trim_mean_when_4_divides_n():
  scipy_stats = pytest.importorskip("scipy.stats")
  rng = np.random.default_rng(0)
  for n in (4, 12, 40):
    x = rng.normal(size=n)
    assert stats.iqm(x) == pytest.approx(scipy_stats.trim_mean(x, 0.25), abs=1e-12)


def test_iqm_ci_matches_the_enumerated_stratified_bootstrap():
  s = np.array([[0.0, 10.0], [1.0, 30.0]])                     # 2 runs x 2 tasks
  outcomes = []
  for i in itertools.product(range(2), repeat=2):              # task 0's resample of the runs
    for j in itertools.product(range(2), repeat=2):            # task 1's, independent
      outcomes.append(stats.iqm(np.stack([s[list(i), 0], s[list(j), 1]], axis=1)))
  (qlo, qhi), margin = _exact_quantiles(outcomes, 0.8)
  assert margin > 0.05
  # By hand: the middle two of the sorted resample; [0,0,10,10] -> 5 and [1,1,30,30] -> 15.5 are the
  # extremes, each with probability 1/16 > 0.1 / 2.
  assert (qlo, qhi) == (5.0, 15.5)
  # A bootstrap pooling all four scores (not stratified by task) would give (0.5, 20.0) instead.
  f = s.ravel()
  pooled = [stats.iqm(f[list(i)]) for i in itertools.product(range(4), repeat=4)]
  assert _exact_quantiles(pooled, 0.8)[0] == [0.5, 20.0]
  value, lo, hi = stats.iqm_ci(s, level=0.8, n_boot=10000, seed=0)
  assert value == pytest.approx((1.0 + 10.0) / 2)
  assert (lo, hi) == (qlo, qhi)


def test_iqm_ci_one_task_is_a_plain_bootstrap_of_runs():
  x = np.array([0.0, 0.0, 0.0, 1.0])
  outcomes = [stats.iqm(x[list(i)]) for i in itertools.product(range(4), repeat=4)]
  (qlo, qhi), margin = _exact_quantiles(outcomes, 0.95)
  assert margin > 0.01
  assert stats.iqm_ci(x, n_boot=10000, seed=5) == (0.0, qlo, qhi)


def _curves():
  """Two conditions x two seeds x three evaluations at env_steps 0, 10, 30."""
  rows = []
  ys = {("a", 0): [0.0, 10.0, 20.0], ("a", 1): [2.0, 4.0, 8.0],
        ("b", 0): [1.0, 1.0, 1.0], ("b", 1): [3.0, 5.0, 9.0]}
  for e, steps in enumerate([0, 10, 30]):
    for (c, seed), y in ys.items():
      rows.append({"condition": c, "seed": seed, "env_steps": steps, "test_return": y[e]})
  return pd.DataFrame(rows)


def test_per_seed_scores_by_hand():
  got = stats.per_seed_scores(_curves(), last=2).set_index(["condition", "seed"])
  # a/0: trapezoid = 10*(0+10)/2 + 20*(10+20)/2 = 50 + 300 = 350 over span 30.
  assert got.loc[("a", 0), "auc"] == pytest.approx(350 / 30)
  assert got.loc[("a", 0), "final"] == pytest.approx(15.0)
  # a/1: 10*(2+4)/2 + 20*(4+8)/2 = 30 + 120 = 150 over 30 = 5.
  assert got.loc[("a", 1), "auc"] == pytest.approx(5.0)
  assert got.loc[("b", 0), "auc"] == pytest.approx(1.0)
  assert got.loc[("b", 1), "final"] == pytest.approx(7.0)
  assert stats.per_seed_scores(_curves(), last=1).set_index(["condition", "seed"]).loc[
    ("b", 1), "final"] == 9.0


def test_per_seed_scores_rejects_bad_input():
  with pytest.raises(ValueError, match="last=0"):
    stats.per_seed_scores(_curves(), last=0)
  with pytest.raises(ValueError, match="robot"):
    stats.per_seed_scores(_curves(), by=("robot",))


def test_summary_table_and_curve_band():
  tab = stats.summary_table(_curves(), last=2, n_boot=10000).set_index("condition")
  assert list(tab.index) == ["a", "b"]
  assert tab.loc["a", "n_seeds"] == 2
  assert tab.loc["a", "final"] == pytest.approx((15.0 + 6.0) / 2)
  # Two seeds: the resampled mean is x0, the midpoint or x1 (p = 1/4, 1/2, 1/4), so the 95 %
  # interval's ends are the two seeds' values themselves.
  assert (tab.loc["a", "final_lo"], tab.loc["a", "final_hi"]) == (6.0, 15.0)
  assert (tab.loc["a", "auc_lo"], tab.loc["a", "auc_hi"]) == pytest.approx((5.0, 350 / 30))
  band = stats.curve_band(_curves(), n_boot=4000)
  assert list(band.columns) == ["condition", "env_steps", "mean", "lo", "hi", "n"]
  assert list(band["condition"]) == ["a"] * 3 + ["b"] * 3
  row = band[(band.condition == "b") & (band.env_steps == 30)].iloc[0]
  assert (row["mean"], row["lo"], row["hi"], row["n"]) == (5.0, 1.0, 9.0, 2)

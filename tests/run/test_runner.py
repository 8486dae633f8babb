"""train_run: a resumed run equals an uninterrupted one; the run folder; a different run in the
same folder is refused; evaluate_run tests the saved policies on another factor value."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from envdesign_jax import run
from tests.helpers.runs import POINT_MASS, RUN_CFG, RUN_KW, tree_equal


def test_resume_equals_uninterrupted_run(tmp_path):
  full = run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / "a"), **RUN_KW)
  part = run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / "b"), max_periods=2,
                       **RUN_KW)
  assert not part.finished and part.periods_done == 2
  rest = run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / "b"), **RUN_KW)
  assert full.finished and rest.finished
  assert tree_equal(full.state, rest.state)
  assert full.curves.equals(rest.curves)
  # the run folder a person uses
  df = pd.read_csv(tmp_path / "b" / "curves.csv")
  assert len(df) == 2 * 2 * (RUN_CFG.total_steps // RUN_CFG.eval_every + 1)
  assert {"seed", "env_steps", "test_return", "test_length", "condition"} <= set(df.columns)
  assert (tmp_path / "b" / "curves.png").stat().st_size > 1000
  assert (tmp_path / "b" / "config.json").exists()
  # a different run in the same folder is refused, not silently mixed
  with pytest.raises(ValueError, match="different run"):
    run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / "b"),
                  **{**RUN_KW, "seeds": [0, 2]})
  # the saved policies tested on another factor value
  ev = run.evaluate_run(str(tmp_path / "b"), n_episodes=3, env=POINT_MASS, action_scale=0.25)
  assert len(ev) == 4 and set(ev.seed) == {0, 1}
  assert np.all(np.isfinite(ev.test_return)) and np.all(ev.test_length == 50)


def test_bad_arguments_are_named(tmp_path):
  with pytest.raises(ValueError, match="segment_evals"):
    run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path), **{**RUN_KW, "segment_evals": 0})
  with pytest.raises(ValueError, match="distinct"):
    run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path), **{**RUN_KW, "seeds": [1, 1]})
  with pytest.raises(ValueError, match=r"seeds must be a sequence of ints .*got 2$"):
    run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path), **{**RUN_KW, "seeds": 2})
  with pytest.raises(ValueError, match=r"'.*nowhere' is not a run folder \(no config\.json"):
    run.evaluate_run(str(tmp_path / "nowhere"))
  with pytest.raises(ValueError, match="env object"):
    run.get_program(POINT_MASS, {"kappa": 0.5}, RUN_CFG)

"""The cross-evaluation experiment end to end, on the fast point-mass toy env."""
import importlib.util
import os

import numpy as np

from tests.helpers.runs import POINT_MASS, RUN_CFG

HERE = os.path.dirname(os.path.abspath(__file__))


def _load():
  spec = importlib.util.spec_from_file_location(
      "cross_evaluation", os.path.join(HERE, "..", "experiments", "cross_evaluation.py"))
  mod = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(mod)
  return mod


def test_cross_evaluation_table(tmp_path):
  ce = _load()
  cfg = RUN_CFG                                     # the runner tests' program, compiled once
  df, md = ce.run(POINT_MASS, "action_scale", [1.0, 0.5], [1.0, 0.25], [0, 1], cfg,
                  str(tmp_path / "ce"), n_episodes=2, log=None)
  assert len(df) == 2 * 2 * 2                       # train values x seeds x test values
  assert set(df.train_value) == {1.0, 0.5} and set(df.test_value) == {1.0, 0.25}
  assert np.all(np.isfinite(df.test_return))
  assert "| 0.5 |" in md and (tmp_path / "ce" / "cross_eval.md").exists()

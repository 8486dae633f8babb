"""run.sweep: conditions that differ in static options train as one program per static group,
one group after the other, each group's result the same as its own train_run; the grouping
itself on the study's static options."""
from __future__ import annotations

import dataclasses

import pandas as pd

from envdesign_jax import run
from tests.helpers.runs import POINT_MASS, RUN_CFG, RUN_KW


def test_grouping_keeps_order_and_splits_static_from_traced():
  groups = run.group_conditions([
      {"action_repeat": 1, "kappa": 0.0}, {"action_repeat": 2}, {"action_repeat": 1, "kappa": 0.5},
      {"control": "pd", "expl_noise": 0.2, "batch_size": 64}, {"hidden_sizes": [32, 32]}])
  assert [g.label for g in groups] == ["action_repeat=1", "action_repeat=2",
                                       "control=pd,batch_size=64", "hidden_sizes=32-32"]
  assert groups[0].conditions == ({"kappa": 0.0}, {"kappa": 0.5})
  assert groups[1].conditions == ({},)
  assert groups[2].conditions == ({"expl_noise": 0.2},)
  assert run.group_conditions([])[0].label == "default"


def test_a_sweep_is_its_groups_train_runs(tmp_path):
  """Two static groups (batch sizes) of the toy env: two run folders, the first holding its two
  conditions in one program, and each group's curves equal to a direct train_run of it."""
  conditions = [{"action_scale": 1.0}, {"action_scale": 0.5},
                {"action_scale": 1.0, "batch_size": 32}]
  kw = {k: v for k, v in RUN_KW.items() if k != "conditions"}
  res = run.sweep(POINT_MASS, RUN_CFG, conditions, out_dir=str(tmp_path / "s"), **kw)
  assert res.finished and set(res.runs) == {"default", "batch_size=32"}
  assert (tmp_path / "s" / "default" / "curves.csv").exists()
  assert (tmp_path / "s" / "batch_size=32" / "config.json").exists()
  df = pd.read_csv(tmp_path / "s" / "curves.csv")
  n_evals = RUN_CFG.total_steps // RUN_CFG.eval_every + 1
  assert len(df) == 3 * 2 * n_evals
  assert df.groupby("group")["condition"].nunique().to_dict() == {"default": 2,
                                                                  "batch_size=32": 1}
  direct = run.train_run(POINT_MASS, dataclasses.replace(RUN_CFG, batch_size=32),
                         run_dir=str(tmp_path / "d"),
                         **{**kw, "conditions": [{"action_scale": 1.0}]})
  assert direct.curves.equals(res.runs["batch_size=32"].curves)

"""A run folder is one run (issue 12): every writer checks its identity (--no-checkpoint too),
a second writer is refused by a lock (a stale one is taken over), a finished run is reported
and not rewritten, a damaged latest checkpoint falls back to the intact one, and a run whose
networks go non-finite stops with a clear error and NaN test returns."""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess

import numpy as np
import pandas as pd
import pytest

from envdesign_jax import run
from envdesign_jax.run import checkpoint, folder
from envdesign_jax.run.runner import TrainingDiverged
from tests.helpers.runs import POINT_MASS, RUN_CFG, RUN_KW


def _bytes(path):
  return open(path, "rb").read()


def test_every_writer_checks_the_identity_and_a_finished_run_is_not_rewritten(tmp_path):
  d = str(tmp_path / "r")
  logs = []
  full = run.train_run(POINT_MASS, RUN_CFG, run_dir=d, **{**RUN_KW, "log": logs.append})
  assert full.finished
  saved = {f: _bytes(os.path.join(d, f)) for f in ("config.json", "curves.csv", "timing.json")}
  # another run (different agent setting) with checkpoint=False: refused, nothing overwritten
  other = dict(RUN_KW, conditions=[dict(c, expl_noise=0.3) for c in RUN_KW["conditions"]])
  with pytest.raises(ValueError, match="holds a different run .*conditions"):
    run.train_run(POINT_MASS, RUN_CFG, run_dir=d, checkpoint=False, **other)
  # another TD3 setting: the error names the field, not the whole config
  with pytest.raises(ValueError, match=r"differs in \['td3'\]: td3\.hidden_sizes folder "
                                       r"\[16, 16\] vs this \[8, 8\]\)"):
    run.train_run(POINT_MASS, dataclasses.replace(RUN_CFG, hidden_sizes=(8, 8)), run_dir=d,
                  checkpoint=False, **RUN_KW)
  # the same finished run again: reported, nothing rewritten (timing.json kept)
  logs.clear()
  again = run.train_run(POINT_MASS, RUN_CFG, run_dir=d, **{**RUN_KW, "log": logs.append})
  assert again.finished and again.curves.equals(full.curves)
  assert any("finished" in line and "nothing rewritten" in line for line in logs), logs
  assert {f: _bytes(os.path.join(d, f)) for f in saved} == saved
  assert not os.path.exists(os.path.join(d, folder.LOCK))


def test_a_differing_field_is_named_and_one_not_set_says_so():
  assert folder.field_diff({"a": 1, "b": {"c": [1, 2]}}, {"a": 1, "b": {"c": [1, 3]}, "d": 0}) \
      == ["b.c folder [1, 2] vs this [1, 3]", "d folder not set vs this 0"]
  assert folder.field_diff(0.5, None, "kappa") == ["kappa folder 0.5 vs this None"]
  assert folder.field_diff({"x": 1}, {"x": 1}) == []


def test_a_second_writer_is_refused_and_a_stale_lock_taken_over(tmp_path):
  d = tmp_path / "r"
  d.mkdir()
  lock = d / folder.LOCK
  lock.write_text(json.dumps({"host": os.uname().nodename, "pid": 1}))      # alive: init
  with pytest.raises(ValueError, match="in use by process 1 on"):
    run.train_run(POINT_MASS, RUN_CFG, run_dir=str(d), max_periods=1, **RUN_KW)
  assert lock.exists() and not (d / "config.json").exists()
  gone = subprocess.Popen(["true"])
  gone.wait()
  lock.write_text(json.dumps({"host": os.uname().nodename, "pid": gone.pid}))  # a killed run
  r = run.train_run(POINT_MASS, RUN_CFG, run_dir=str(d), max_periods=1, **RUN_KW)
  assert r.periods_done == 1 and not lock.exists()


def test_a_damaged_latest_checkpoint_is_skipped_on_resume(tmp_path):
  d = str(tmp_path / "r")
  full = run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / "full"), **RUN_KW)
  run.train_run(POINT_MASS, RUN_CFG, run_dir=d, max_periods=3, **RUN_KW)   # checkpoints 2, 3
  mngr = checkpoint.manager(d)
  assert mngr.all_steps() == [2, 3]
  step3 = checkpoint.step_dir(mngr, 3)
  mngr.close()
  victim = max((os.path.join(r, f) for r, _, fs in os.walk(step3) for f in fs
                if f != checkpoint.MANIFEST), key=os.path.getsize)
  data = bytearray(_bytes(victim))
  data[len(data) // 2] ^= 1
  open(victim, "wb").write(bytes(data))
  logs = []
  rest = run.train_run(POINT_MASS, RUN_CFG, run_dir=d, **{**RUN_KW, "log": logs.append})
  warn = [line for line in logs if line.startswith("warning:")]
  assert len(warn) == 1 and "step 3" in warn[0] and "restored step 2" in warn[0], logs
  assert rest.finished and rest.curves.equals(full.curves)


def test_non_finite_networks_stop_the_run_with_nan_returns(tmp_path):
  d = str(tmp_path / "r")
  conds = [dict(RUN_KW["conditions"][0], critic_lr=1e-3),
           dict(RUN_KW["conditions"][1], critic_lr=1e30, actor_lr=1e30)]
  with pytest.raises(TrainingDiverged, match="training diverged: non-finite network weights"
                     r".*critic_lr': 1e\+30.*seed 0"):
    run.train_run(POINT_MASS, RUN_CFG, run_dir=d, **{**RUN_KW, "conditions": conds})
  df = pd.read_csv(os.path.join(d, "curves.csv"))
  last = df[df.env_steps == df.env_steps.max()]
  assert last[last.critic_lr > 1].test_return.isna().all()
  assert np.isfinite(last[last.critic_lr < 1].test_return).all()


def test_a_run_that_cannot_fit_is_refused_up_front_with_the_figure(tmp_path):
  huge = dataclasses.replace(RUN_CFG, total_steps=4 * 10**10, eval_every=10**10)
  with pytest.raises(ValueError, match=r"needs about [\d.]+ GB per device .* more than the "
                     r"[\d.]+ GB of"):
    run.train_run(POINT_MASS, huge, run_dir=str(tmp_path / "never"), **RUN_KW)
  assert not (tmp_path / "never").exists()

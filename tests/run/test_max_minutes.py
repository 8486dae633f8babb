"""train_run(max_minutes=...) / --max-minutes: a run on a lent machine stops at a segment
boundary before its time is up, keeps what it wrote, and a rerun finishes it with the curves of
an uninterrupted run. The clock is a fake one (10 s per reading) so the test does not depend on
the machine's speed."""
from __future__ import annotations

import json
import types

import pytest

from envdesign_jax import run
from envdesign_jax.cli.train import build_parser
from envdesign_jax.run import runner
from tests.helpers.runs import POINT_MASS, RUN_CFG, RUN_KW


def test_stops_at_a_segment_boundary_and_resumes(tmp_path, monkeypatch):
  full = run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / "full"), **RUN_KW)
  clock = {"t": 0.0}

  def fake_time():
    clock["t"] += 10.0
    return clock["t"]

  monkeypatch.setattr(runner, "time", types.SimpleNamespace(time=fake_time))
  lines = []
  part = run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / "b"), max_minutes=1.5,
                       **{**RUN_KW, "log": lines.append})
  assert 0 < part.periods_done < RUN_CFG.total_steps // RUN_CFG.eval_every
  assert not part.finished
  assert any("--max-minutes" in x for x in lines), lines
  n_rows = 2 * 2 * (part.periods_done + 1)              # conditions x seeds x evaluations
  assert len(part.curves) == n_rows
  monkeypatch.undo()
  rest = run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / "b"), **RUN_KW)
  assert rest.finished and rest.curves.equals(full.curves)


def test_max_minutes_must_be_positive(tmp_path):
  with pytest.raises(ValueError, match="max_minutes"):
    run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path), max_minutes=0, **RUN_KW)


def test_the_train_command_takes_max_minutes():
  assert build_parser().parse_args(["--max-minutes", "25"]).max_minutes == 25.0


def _timing(folder, **change):
  path = folder / "timing.json"
  t = {**json.loads(path.read_text()), **change}
  path.write_text(json.dumps(t))
  return t


def test_a_resumed_call_judges_its_first_segment_by_the_last_calls_timing(tmp_path):
  """A resumed call has trained no segment of its own when it first checks the deadline: it
  goes by the folder's timing.json from the last call on the same device. Here that says a
  segment takes an hour, so with 5 minutes left it stops before training, and keeps that
  timing.json for the next call; the same folder whose timing.json names another device (no
  estimate) trains on to the end."""
  for name in ("slow", "other"):
    run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / name), max_periods=1, **RUN_KW)
  step_us = 3600e6 / RUN_CFG.eval_every                       # an hour per 1-period segment
  slow = _timing(tmp_path / "slow", us_per_training_step=step_us)
  _timing(tmp_path / "other", us_per_training_step=step_us, device="another device")
  lines = []
  part = run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / "slow"), max_minutes=5,
                       **{**RUN_KW, "log": lines.append})
  assert part.periods_done == 1 and not part.finished
  assert any("--max-minutes" in x for x in lines), lines
  assert json.loads((tmp_path / "slow" / "timing.json").read_text()) == slow
  rest = run.train_run(POINT_MASS, RUN_CFG, run_dir=str(tmp_path / "other"), max_minutes=5,
                       **RUN_KW)
  assert rest.finished

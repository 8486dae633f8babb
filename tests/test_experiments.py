"""The cross-evaluation experiment end to end, on the fast point-mass toy env."""
import importlib.util
import os

import numpy as np
import pytest

from envdesign_jax.run import run_info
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
  assert f"at commit {run_info.source_state()['commit'][:9]}" in md      # this checkout's commit
  assert (tmp_path / "ce" / "run_info.json").exists()


def test_cross_evaluation_refuses_bad_values_before_training(tmp_path, capsys):
  mod = _load()
  out = str(tmp_path / "never")
  for argv, match in ((["--test", ""], "--test needs at least one value"),
                      (["--train", "0,2"], "--train: kappa must be a number in"),
                      (["--test", "0,abc"], "--test takes comma-separated numbers")):
    with pytest.raises(SystemExit) as e:
      mod.main(argv + ["--out", out])
    assert e.value.code != 0
    assert match in capsys.readouterr().err + str(e.value.code)
  assert not os.path.exists(out)


def test_collect_check_names_a_run_folder_another_training_replaces(tmp_path, capsys):
  """experiments/gpu/collect_check.py: a folder of the same name trained at another time (a
  baseline trained again on the device) is unpacked but named in a warning; the same training
  grown longer (a resumed run) is not; shorter curves are refused."""
  spec = importlib.util.spec_from_file_location(
      "collect_check", os.path.join(os.path.dirname(__file__), "..", "experiments", "gpu",
                                    "collect_check.py"))
  check = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(check)

  def folder(root, name, started, n_rows):
    d = tmp_path / root / "runs" / "hopper" / name
    d.mkdir(parents=True)
    (d / "run_info.json").write_text(f'[{{"started_utc": "{started}"}}]')
    (d / "curves.csv").write_text("env_steps,seed\n" + "".join(f"{i},0\n" for i in range(n_rows)))
  folder("dest", "default-aaaa", "2026-12-23T22:04", 3)
  folder("dest", "default-bbbb", "2026-12-21T18:00", 2)
  folder("new", "default-aaaa", "2026-12-24T00:28", 3)        # trained again
  folder("new", "default-bbbb", "2026-12-21T18:00", 3)        # the same run, resumed
  check.main(str(tmp_path / "new"), str(tmp_path / "dest"))
  out = capsys.readouterr().out
  assert "WARNING" in out and "runs/hopper/default-aaaa: trained 2026-12-23T22:04" in out
  assert "2026-12-24T00:28 in the archive" in out and "default-bbbb" not in out
  folder("short", "default-bbbb", "2026-12-21T18:00", 1)
  with pytest.raises(SystemExit, match="runs/hopper/default-bbbb: .* has 2 curve rows"):
    check.main(str(tmp_path / "short"), str(tmp_path / "dest"))


def test_seed_study_tops_up_a_work_folder_for_a_second_plan(tmp_path, capsys):
  """experiments/gpu/seed_study.py: a fresh work folder gets results/'s sections of the plan's
  seeds and budget and the runs of every robot but those a representation item names; a work
  folder that holds a study already (study.sh RESTART=1, another PLAN) gets only what it lacks,
  its own sections and folders kept (2026-12-24: a second PLAN's section covered Ant alone)."""
  spec = importlib.util.spec_from_file_location(
      "seed_study", os.path.join(HERE, "..", "experiments", "gpu", "seed_study.py"))
  seed = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(seed)
  src, dest = tmp_path / "results", tmp_path / "work"
  for sec, seeds in (("isd", [0, 1]), ("survival_bonus", [0, 1]), ("old", [0, 1, 2])):
    (src / sec).mkdir(parents=True)
    (src / sec / "findings.json").write_text(f'{{"seeds": {seeds}, "budget": 400}}')
  for robot, name in (("hopper", "default-aaaa"), ("hopper", "default-bbbb"),
                      ("ant", "default-cccc")):
    (src / "runs" / robot / name).mkdir(parents=True)
    (src / "runs" / robot / name / "curves.csv").write_text("results\n")
  seed.main(str(src), str(dest), "2", "400", "hopper=representation ant=isd")
  assert sorted(os.listdir(dest)) == ["isd", "runs", "survival_bonus"]   # "old": 3 seeds
  assert os.listdir(dest / "runs") == ["ant"]
  assert "not seeded: runs/hopper/" in capsys.readouterr().out
  # the first plan trained Hopper's baseline again and rewrote isd/
  (dest / "runs" / "hopper" / "default-aaaa").mkdir(parents=True)
  (dest / "runs" / "hopper" / "default-aaaa" / "curves.csv").write_text("device\n")
  (dest / "isd" / "findings.json").write_text('{"seeds": [0, 1], "budget": 400, "new": 1}')
  (dest / "survival_bonus" / "findings.json").unlink()
  (dest / "survival_bonus").rmdir()
  seed.main(str(src), str(dest), "2", "400", "ant=survival_bonus")
  assert sorted(os.listdir(dest / "runs" / "hopper")) == ["default-aaaa", "default-bbbb"]
  assert (dest / "runs" / "hopper" / "default-aaaa" / "curves.csv").read_text() == "device\n"
  assert '"new": 1' in (dest / "isd" / "findings.json").read_text()
  assert os.path.isfile(dest / "survival_bonus" / "findings.json")
  assert "runs/hopper/ (1 folder(s) beside 1 of this work folder)" in capsys.readouterr().out
  # Ant, seeded by the first plan, named for representation now: its seeded folders keep no
  # checkpoints, which the stages would need
  seed.main(str(src), str(dest), "2", "400", "ant=representation")
  out = capsys.readouterr().out
  assert "not seeded: runs/ant/" in out and "WARNING: runs/ant/ of this work folder" in out

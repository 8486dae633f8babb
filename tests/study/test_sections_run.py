"""Every section end to end on the CPU at a tiny budget on Hopper: training, figure, table,
findings, README, STUDY.md; a rerun trains nothing; a cut-off section says what is missing.
The termination and torque_limits sections run in CI (one program each: the curricula are
traced schedules); the others are marked slow (several programs of minutes of compile each on
two cores, or the ISD generalisation table)."""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import time
import types

import pandas as pd
import pytest

from envdesign_jax.robots import asset_digest
from envdesign_jax.run import load_policies, run_info
from envdesign_jax.study import SECTIONS, Settings, run_sections
from envdesign_jax.study import train as study_train
from envdesign_jax.study.__main__ import main as study_main
from envdesign_jax.td3 import TD3Config

TINY = TD3Config(total_steps=400, start_steps=200, eval_every=200, eval_episodes=2,
                 hidden_sizes=(16, 16))
SEEDS = (0, 1)
N_EVALS = 3


def _settings(out, **kw) -> Settings:
  return Settings(TINY, SEEDS, str(out), segment_evals=1, log=None, **kw)


def _check_outputs(out, name, n_conditions, robot="hopper"):
  d = os.path.join(out, name)
  curves = pd.read_csv(os.path.join(d, "curves.csv"))
  assert len(curves) == n_conditions * len(SEEDS) * N_EVALS
  assert set(curves.robot) == {robot} and curves.finished.all()
  table = pd.read_csv(os.path.join(d, "table.csv"))
  assert len(table) == n_conditions and (table.n_seeds == len(SEEDS)).all()
  assert os.path.getsize(os.path.join(d, "figure.png")) > 1000
  readme = open(os.path.join(d, "README.md")).read()
  assert "Every condition finished." in readme and "seeds: [0, 1]" in readme
  assert "budget: 400 env steps" in readme and "device(s) that trained them: cpu:" in readme
  for folder in set(curves.run_folder):         # the commit that trained them, from run_info
    sha = run_info.read(os.path.join(out, folder))[-1]["git"]["commit"]
    assert sha and f"- commit that trained the runs: {sha}" in readme
  fj = json.load(open(os.path.join(d, "findings.json")))
  assert len(fj["findings"]) == n_conditions - 1 and fj["missing"] == []
  study = open(os.path.join(out, "STUDY.md")).read()
  assert all(line in study for line in fj["lines"])
  return curves, fj


@pytest.fixture(scope="module")
def termination(tmp_path_factory):
  out = tmp_path_factory.mktemp("study")
  run_sections([SECTIONS["termination"]], ["hopper"], _settings(out), "cmd termination")
  return out


def test_termination_end_to_end(termination):
  curves, fj = _check_outputs(str(termination), "termination", 2)
  assert set(curves.condition) == {"time limit terminal", "infinite bootstrap"}
  (f,) = fj["findings"]
  assert f["condition"] == "infinite bootstrap" and f["reference"] == "time limit terminal"
  # both conditions are one program: one run folder holds them
  assert curves.run_folder.nunique() == 1
  assert "- command: `cmd termination`" in (termination / "termination" / "README.md").read_text()


def test_rerunning_trains_nothing(termination, monkeypatch):
  timing = next((termination / "runs" / "hopper").glob("*/timing.json"))
  before = (timing.stat().st_mtime, (termination / "termination" / "curves.csv").read_text())

  def refuse(*a, **k):
    raise AssertionError("train_run called on a finished study")
  monkeypatch.setattr(study_train, "train_run", refuse)
  run_sections([SECTIONS["termination"]], ["hopper"], _settings(termination), "cmd again")
  assert (timing.stat().st_mtime, (termination / "termination" / "curves.csv").read_text()) \
      == before
  # the rerun trained nothing, and a --report-only call neither: both rewrite the outputs and
  # keep the command that trained
  run_sections([SECTIONS["termination"]], ["hopper"], _settings(termination), "cmd report",
               train=False)
  readme = (termination / "termination" / "README.md").read_text()
  assert "- command: `cmd termination`" in readme and "earlier command" not in readme
  assert "cmd again" not in readme and "cmd report" not in readme


def test_a_call_for_another_robot_keeps_the_robots_with_results(termination, tmp_path,
                                                                 monkeypatch):
  """--robots walker2d on a folder where Hopper's termination runs finished: the section's
  outputs cover Hopper (finished, unchanged numbers) and Walker2D (not started), and no robot
  without a run of the section (HalfCheetah, Ant)."""
  out = tmp_path / "study"
  shutil.copytree(termination, out)
  before = pd.read_csv(out / "termination" / "table.csv")
  calls = []

  def stopped(robot, config, seeds, path, **kw):
    calls.append(robot)
    return types.SimpleNamespace(finished=False)
  monkeypatch.setattr(study_train, "train_run", stopped)
  run_sections([SECTIONS["termination"]], ["walker2d"], _settings(out), "cmd walker2d")
  assert calls == ["walker2d"]
  after = pd.read_csv(out / "termination" / "table.csv")
  pd.testing.assert_frame_equal(after, before)
  readme = (out / "termination" / "README.md").read_text()
  assert "| walker2d | time limit terminal | not started |" in readme
  assert "| hopper | infinite bootstrap | finished |" in readme
  assert "halfcheetah" not in readme and "| ant |" not in readme
  fj = json.load(open(out / "termination" / "findings.json"))
  assert [f["robot"] for f in fj["findings"]] == ["hopper"]
  assert fj["missing"] == ["walker2d time limit terminal: not started",
                           "walker2d infinite bootstrap: not started"]


def test_a_robot_beyond_the_section_s_own_keeps_its_results(termination, tmp_path):
  """A section run on a robot it does not list (Hopper's survival bonus, where the paper ran
  Walker2D only): a later report of the section's own robots still covers that robot's
  finished runs, after its own (here termination listed for Walker2D alone)."""
  out = tmp_path / "study"
  shutil.copytree(termination, out)
  before = pd.read_csv(out / "termination" / "table.csv")
  walker_only = dataclasses.replace(SECTIONS["termination"], robots=("walker2d",))
  run_sections([walker_only], None, _settings(out), "cmd report", train=False)
  pd.testing.assert_frame_equal(pd.read_csv(out / "termination" / "table.csv"), before)
  fj = json.load(open(out / "termination" / "findings.json"))
  assert [f["robot"] for f in fj["findings"]] == ["hopper"]
  assert fj["missing"][0] == "walker2d time limit terminal: not started"
  # Hopper's only run of torque_limits is its reference (lambda = 1, the shared baseline):
  # that alone does not bring Hopper into a section that does not list it
  walker_torque = dataclasses.replace(SECTIONS["torque_limits"], robots=("walker2d",))
  run_sections([walker_torque], None, _settings(out), "cmd report", train=False)
  fj = json.load(open(out / "torque_limits" / "findings.json"))
  assert fj["findings"] == [] and all(m.startswith("walker2d ") for m in fj["missing"])
  assert "hopper" not in (out / "torque_limits" / "README.md").read_text()


def test_only_the_sections_a_call_trained_record_its_command(termination, tmp_path, monkeypatch):
  """termination + survival_bonus on a folder where termination finished: only survival_bonus's
  programs train, so only its README names this call's command."""
  out = tmp_path / "study"
  shutil.copytree(termination, out)
  calls = []

  def stopped(robot, config, seeds, path, **kw):
    calls.append(path)
    return types.SimpleNamespace(finished=False)
  monkeypatch.setattr(study_train, "train_run", stopped)
  run_sections([SECTIONS["termination"], SECTIONS["survival_bonus"]], ["hopper"], _settings(out),
               "cmd both")
  assert calls                                   # survival_bonus's programs were taken up
  term = (out / "termination" / "README.md").read_text()
  assert "- command: `cmd termination`" in term and "cmd both" not in term
  assert "- command: `cmd both`" in (out / "survival_bonus" / "README.md").read_text()


def test_a_section_no_call_trained_names_no_command(termination, tmp_path):
  """control_frequency reported (--report-only) on a folder where only its reference (AR=1, the
  termination section's default run) finished: the README, findings.json and STUDY.md say that
  no command trained it, instead of naming the report call or another section's command."""
  out = tmp_path / "study"
  shutil.copytree(termination, out)
  # as the report of an older version left it: the report call recorded as the command
  (out / "control_frequency").mkdir()
  (out / "control_frequency" / "findings.json").write_text(json.dumps(
      {"commands": ["python -m envdesign_jax.study control_frequency --report-only"]}))
  run_sections([SECTIONS["control_frequency"]], ["hopper"], _settings(out), "cmd report",
               train=False)
  readme = (out / "control_frequency" / "README.md").read_text()
  assert "| hopper | AR=1 | finished |" in readme and "| hopper | AR=2 | not started |" in readme
  assert "- command: none yet" in readme
  assert "cmd report" not in readme and "cmd termination" not in readme
  fj = json.load(open(out / "control_frequency" / "findings.json"))
  assert fj["commands"] == [] and fj["command"] is None
  study = (out / "STUDY.md").read_text()
  part = study.split("(`control_frequency`)")[1].split("## ")[0]
  assert "command: none yet" in part and "cmd report" not in part
  assert "`cmd termination`" in study.split("(`termination`)")[1]


def test_a_cut_off_section_lists_what_is_missing(tmp_path, monkeypatch):
  """No time left: nothing starts; the README and STUDY.md say what is missing."""
  monkeypatch.setattr(study_train, "train_run", lambda *a, **k: pytest.fail("trained"))
  run_sections([SECTIONS["termination"]], ["hopper"], _settings(tmp_path, deadline=time.time()),
               "cmd cut")
  readme = (tmp_path / "termination" / "README.md").read_text()
  assert "2 of 2 condition(s) not finished" in readme
  assert "| hopper | infinite bootstrap | not started |" in readme
  study = (tmp_path / "STUDY.md").read_text()
  assert "- no finished comparison yet" in study
  assert "- missing: hopper time limit terminal: not started" in study


def test_a_program_stopped_by_the_deadline_is_not_taken_up_again(tmp_path, monkeypatch):
  """run_sections trains in two passes (before and after the stages that make the phase and
  pre-trained jobs possible); a program the first pass stopped at --max-minutes must not be
  resumed by the second, which would run it a whole segment past the deadline."""
  calls = []

  def stopped(robot, config, seeds, path, **kw):
    calls.append((path, kw["max_minutes"]))
    return types.SimpleNamespace(finished=False)
  monkeypatch.setattr(study_train, "train_run", stopped)
  run_sections([SECTIONS["termination"]], ["hopper"],
               _settings(tmp_path, deadline=time.time() + 600), "cmd stopped")
  assert len(calls) == 1 and 0 < calls[0][1] <= 10


def test_a_program_that_fails_does_not_stop_the_others(tmp_path, monkeypatch, capsys):
  """PLAN items in one call (study.sh): Hopper's termination program raises (not a divergence);
  Walker2D's still trains, every section is written, and the call then fails naming Hopper's
  program (exit status 1), so nothing of the rest is lost to one robot's error."""
  calls = []

  def train(robot, config, seeds, path, **kw):
    calls.append(robot)
    if robot == "hopper":
      raise RuntimeError("out of memory (a stand-in)")
    return types.SimpleNamespace(finished=False)
  monkeypatch.setattr(study_train, "train_run", train)
  code = study_main(["hopper=termination walker2d=termination", "--budget", "400", "--seeds",
                     "2", "--start-steps", "200", "--eval-every", "200", "--out", str(tmp_path)])
  assert code == 1 and calls == ["hopper", "walker2d"]
  err = capsys.readouterr().err
  assert "runs/hopper/default-" in err and "RuntimeError: out of memory (a stand-in)" in err
  readme = (tmp_path / "termination" / "README.md").read_text()
  assert "| walker2d | infinite bootstrap | not started |" in readme
  assert (tmp_path / "STUDY.md").exists()


TINY_ARGS = ["--robots", "hopper", "--budget", "400", "--seeds", "2", "--start-steps", "200",
             "--eval-every", "200", "--eval-episodes", "2", "--hidden", "16,16",
             "--segment-evals", "1"]


def test_conditions_trains_only_the_named_ones_and_reports_the_rest(tmp_path, monkeypatch):
  """--conditions: the named conditions (a fixed limit and a curriculum) train as one program,
  nothing else trains, and the section's outputs still list every condition, the rest as not
  started."""
  calls = []

  def stopped(robot, config, seeds, path, **kw):
    calls.append(kw["conditions"])
    return types.SimpleNamespace(finished=False)
  monkeypatch.setattr(study_train, "train_run", stopped)
  study_main(["torque_limits", *TINY_ARGS, "--out", str(tmp_path),
              "--conditions", "lambda=0.6, torque curriculum 1.6->1"])
  assert calls == [[{"torque_scale": 0.6},
                    {"curriculum_torque_scale": "linear:1.6:1.0:0.0:200.0"}]]
  readme = (tmp_path / "torque_limits" / "README.md").read_text()
  n = len(SECTIONS["torque_limits"].conditions("hopper", 400))
  assert f"{n} of {n} condition(s) not finished" in readme
  assert "| hopper | lambda=1.6 | not started |" in readme


def test_an_unknown_condition_is_refused_before_anything_is_written(tmp_path, monkeypatch, capsys):
  monkeypatch.setattr(study_train, "train_run", lambda *a, **k: pytest.fail("trained"))
  with pytest.raises(SystemExit) as e:
    study_main(["torque_limits", *TINY_ARGS, "--out", str(tmp_path / "out"),
                "--conditions", "lambda=0.6,lambda=0.7"])
  assert e.value.code == 2
  err = capsys.readouterr().err
  assert "unknown condition(s) ['lambda=0.7']" in err and "'torque curriculum 1.6->1'" in err
  assert not (tmp_path / "out").exists()


def test_torque_limits_with_its_curricula_is_one_program(tmp_path):
  """The curricula are traced schedules (curriculum_<factor>): the section's seven conditions,
  curricula and fixed limits alike, train in one program and one folder."""
  run_sections([SECTIONS["torque_limits"]], ["hopper"], _settings(tmp_path), "cmd torque_limits")
  n = len(SECTIONS["torque_limits"].conditions("hopper", TINY.total_steps))
  curves, _ = _check_outputs(str(tmp_path), "torque_limits", n)
  assert curves.run_folder.nunique() == 1
  folder = tmp_path / curves.run_folder.iloc[0]
  record = json.load(open(folder / "config.json"))
  conds = record["conditions"]
  assert record["asset"] == asset_digest("hopper")   # the physics it ran (test_asset_identity)
  assert {"curriculum_torque_scale": "linear:1.6:1.0:0.0:200.0"} in conds
  assert {"curriculum_kappa": "linear:1.0:0.0:0.0:200.0"} in conds
  # the cross-test: the five fixed-lambda policies (no curriculum, no kappa condition) each run
  # on every lambda; the test lambda reaches the env (a policy's returns differ across it)
  gen = pd.read_csv(tmp_path / "torque_limits" / "generalisation.csv")
  lambdas = {0.6, 0.8, 1.0, 1.2, 1.6}
  assert len(gen) == 5 * 5 * len(SEEDS) and gen.test_return.notna().all()
  assert set(gen.train_value) == lambdas and set(gen.test_value) == lambdas
  assert set(gen.condition) == {f"lambda={x:g}" for x in lambdas}
  spread = gen.groupby(["train_value", "seed"]).test_return.nunique()
  assert (spread > 1).all(), spread
  lines = [x for x in json.load(open(tmp_path / "torque_limits" / "findings.json"))["lines"]
           if x.endswith("(generalisation)")]
  assert len(lines) == 4 and all("tested at lambda = 1, trained at lambda = " in x for x in lines)
  assert "Tested at lambda = 1:" in (tmp_path / "torque_limits" / "generalisation.md").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["isd", "representation", "control_frequency", "action_space",
                                  "survival_bonus"])
def test_section_end_to_end(name, tmp_path):
  sec = SECTIONS[name]
  # a tiny run's policy falls within a few steps, too soon for a gait period: the phase
  # condition then takes the fallback period (the README says so)
  run_sections([sec], ["hopper"], _settings(tmp_path, phase_period_fallback=0.5), f"cmd {name}")
  n = len(sec.conditions("hopper", TINY.total_steps))
  curves, _ = _check_outputs(str(tmp_path), name, n)
  if name == "isd":
    gen = pd.read_csv(tmp_path / "isd" / "generalisation.csv")
    assert len(gen) == 8 * 8 * len(SEEDS) and gen.test_return.notna().all()
    assert "| 0.5 |" in (tmp_path / "isd" / "generalisation.md").read_text()
  if name == "representation":
    info = json.load(open(tmp_path / "representation" / "stages.json"))["hopper"]
    assert info["seed"] in SEEDS and "period" in info["period"]
    assert "representation" not in info     # the spec is pinned in the run, not cached here
    readme = (tmp_path / "representation" / "README.md").read_text()
    assert "baseline controller = seed" in readme
    # moved, and copied without checkpoints (as results/ holds it): still every run finished
    moved = tmp_path / "moved"
    shutil.copytree(tmp_path, moved, ignore=shutil.ignore_patterns("checkpoints", "policy"))
    run_sections([sec], ["hopper"], _settings(moved, phase_period_fallback=0.5), "cmd",
                 train=False)
    assert "Every condition finished." in (moved / "representation" / "README.md").read_text()
    assert (moved / "representation" / "table.md").read_text() == \
        (tmp_path / "representation" / "table.md").read_text()
    # moved whole, with its checkpoints, and the old tree gone: the pre-trained run's policies
    # load (its baseline found beside it) and a rerun trains nothing
    whole = tmp_path / "whole"
    shutil.copytree(tmp_path, whole, ignore=shutil.ignore_patterns("moved", "whole"))
    os.rename(tmp_path / "runs", tmp_path / "runs_gone")
    pre = next(f for f in os.listdir(whole / "runs" / "hopper") if "+representation" in f)
    td3, agent, record = load_policies(str(whole / "runs" / "hopper" / pre))
    # as recorded where it trained: the baseline's best seed at its last checkpoint
    assert record["representation"] == \
        f"{tmp_path / 'runs' / 'hopper' / info['folder']}:{info['seed']}@{N_EVALS - 1}"
    assert td3.nets.representation is not None
    before = sorted(os.listdir(whole / "runs" / "hopper"))
    run_sections([sec], ["hopper"], _settings(whole, phase_period_fallback=0.5), "cmd")
    assert sorted(os.listdir(whole / "runs" / "hopper")) == before
    assert (whole / "representation" / "table.md").read_text() == \
        (moved / "representation" / "table.md").read_text()
  if name == "control_frequency":
    assert curves.run_folder.nunique() == 2      # the baseline; AR 2-4 in one held program
    ar3 = curves[curves.condition == "AR=3"].env_steps.max()
    assert ar3 == TINY.total_steps               # held: evaluated every eval_every env steps

"""``--plan``: the programs a study call would train, counted by hand against the sections'
conditions (study.md), and their state read from run folders written here (config.json and
curves.csv, as train_run leaves them without checkpoints). Nothing trains."""
from __future__ import annotations

import dataclasses
import json
import os

import pytest

from envdesign_jax.study import SECTIONS, Settings
from envdesign_jax.study.__main__ import main
from envdesign_jax.study.estimate import Program, gpu_timings
from envdesign_jax.study.jobs import make_job
from envdesign_jax.study.plan import describe
from envdesign_jax.td3 import TD3Config

BUDGET = 100_000
CONFIG = TD3Config(total_steps=BUDGET)        # evaluations every 5000 env steps: 21 in all
SEEDS = (0, 1, 2, 3, 4)


def _settings(out) -> Settings:
  return Settings(CONFIG, SEEDS, str(out), log=None)


def _folder(out, robot, name, n_evals, checkpoints=False, bootstrap=False, no_contacts=False):
  """The default (reference) run of ``robot`` with ``n_evals`` evaluations of each seed (with
  ``bootstrap``, grouped with the infinite-bootstrap condition, as the termination section
  trains it; with ``no_contacts``, with the contacts-off condition, as representation does)."""
  job = make_job(robot, SECTIONS["termination"].conditions(robot, BUDGET)[0], CONFIG)
  d = os.path.join(out, "runs", robot, name)
  os.makedirs(os.path.join(d, "checkpoints") if checkpoints else d)
  conds = ([{}] + ([{"infinite_bootstrap": 1.0}] if bootstrap else [])
           + ([{"contact_flags": 0.0}] if no_contacts else []))
  labels = (["default"] + (["infinite_bootstrap=1.0"] if bootstrap else [])
            + (["contact_flags=0.0"] if no_contacts else []))
  with open(os.path.join(d, "config.json"), "w") as f:
    json.dump({**job.record(CONFIG, SEEDS), "conditions": conds}, f)
  with open(os.path.join(d, "curves.csv"), "w") as f:
    f.write("env_steps,seed,condition,test_return\n")
    f.write("".join(f"{5000 * i},{seed},{c},1.0\n" for i in range(n_evals) for c in labels
                    for seed in SEEDS))
  return d


def test_one_program_holds_every_condition_of_one_static_config(tmp_path):
  """Hopper's isd + termination + torque_limits on an empty folder: 8 kappas + infinite
  bootstrap + lambda 0.6, 0.8, 1.2, 1.6 + the two curricula + kappa = 1 tested at 0 (lambda = 1
  is kappa = 0) = 16 conditions, one program (the GPU's 80-run program, results/README.md)."""
  text = describe([SECTIONS[n] for n in ("isd", "termination", "torque_limits")], ["hopper"],
                  _settings(tmp_path))
  assert "hopper: 1 program(s) to train, 0 more after the baseline, 0 condition(s) finished" \
      in text
  (line,) = [x for x in text.splitlines() if x.startswith("  train:")]
  assert line.startswith("  train: 16 condition(s) x 5 seed(s) = 80 runs, 100000 agent steps")
  assert line.endswith(": not started")
  assert "in all: 1 program(s) to train (80 runs), at most 0 more after their baseline" in text
  assert not os.path.exists(tmp_path / "runs")          # nothing written


def test_static_configs_are_programs_of_their_own(tmp_path):
  """Hopper's representation + control_frequency: the baseline (= AR=1) with no contacts (a
  traced switch, params.contact_flags) is one program, AR 2, 3, 4 another (held: the repeat a
  traced count, stepped by env steps); phase and pre-trained wait on the baseline."""
  text = describe([SECTIONS["representation"], SECTIONS["control_frequency"]], ["hopper"],
                  _settings(tmp_path))
  train = [x for x in text.splitlines() if x.startswith("  train:")]
  assert len(train) == 2
  assert any("15 runs, 100000 env steps (each run acting every AR of them) [control_frequency:"
             "AR=2, control_frequency:AR=3, control_frequency:AR=4]" in x for x in train)
  # AR=1 is the same job as the baseline; no contacts trains beside it
  assert any("10 runs, 100000 agent steps [representation:baseline, representation:no contacts]"
             in x for x in train)
  later = [x for x in text.splitlines() if x.startswith("  after the baseline:")]
  assert [x.split("[")[1].split("]")[0] for x in later] == ["representation:phase",
                                                           "representation:pre-trained"]
  assert all(x.endswith("its baseline trains first") for x in later)
  assert "in all: 2 program(s) to train (25 runs), at most 2 more after their baseline" in text


def test_finished_cut_off_and_checkpointless_runs_are_told_apart(tmp_path):
  """A finished Hopper baseline without checkpoints (as results/ keeps it): stage 2 cannot train
  there; a Walker2D baseline cut off at 9 of 21 evaluations is a program to train again."""
  _folder(tmp_path, "hopper", "default-aaaa", 21)
  _folder(tmp_path, "walker2d", "default-bbbb", 9, no_contacts=True)
  text = describe([SECTIONS["representation"]], ["hopper", "walker2d"], _settings(tmp_path))
  lines = text.splitlines()
  assert "  finished in default-aaaa: [representation:baseline]" in lines
  hopper_later = [x for x in lines if x.startswith("  after the baseline:")][:2]
  assert all("cannot train here: its baseline's folder default-aaaa keeps no checkpoint" in x
             for x in hopper_later)
  (cut,) = [x for x in lines if "[representation:baseline, representation:no contacts]" in x
            and x.startswith("  train:")]
  assert cut.endswith("cut off at 9 of 21 evaluations in default-bbbb (a rerun resumes)")
  # with its checkpoints the finished baseline lets stage 2 train
  _folder(tmp_path / "ck", "hopper", "default-cccc", 21, checkpoints=True)
  text = describe([SECTIONS["representation"]], ["hopper"], _settings(tmp_path / "ck"))
  assert text.count("its baseline is finished") == 2
  # a copy trained again with its checkpoints beside the checkpointless one: the stage cache
  # names it, so --plan reads it as the real call does (resolve._baseline_info), while the
  # finished baseline that the sections report stays default-aaaa
  _folder(tmp_path, "hopper", "default-eeee", 21, checkpoints=True, no_contacts=True)
  os.makedirs(tmp_path / "representation")
  (tmp_path / "representation" / "stages.json").write_text(
      json.dumps({"hopper": {"folder": "default-eeee", "seed": 0, "trained": ""}}))
  lines = describe([SECTIONS["representation"]], ["hopper"], _settings(tmp_path)).splitlines()
  assert "  finished in default-aaaa: [representation:baseline]" in lines
  assert sum("its baseline is finished" in x for x in lines
             if x.startswith("  after the baseline:")) == 2


def test_a_run_cut_off_in_another_grouping_is_not_resumed(tmp_path):
  """Hopper's baseline cut off inside a termination program (with infinite bootstrap): a
  representation call groups the baseline with no contacts, in another folder, so it trains
  afresh."""
  _folder(tmp_path, "hopper", "default-dddd", 9, bootstrap=True)
  text = describe([SECTIONS["representation"]], ["hopper"], _settings(tmp_path))
  (line,) = [x for x in text.splitlines()
             if "[representation:baseline, representation:no contacts]" in x]
  assert "not started (a run cut off at 9 of 21 evaluations in default-dddd" in line
  assert "in another grouping: it trains afresh in default-" in line
  # the termination call itself resumes it
  text = describe([SECTIONS["termination"]], ["hopper"], _settings(tmp_path))
  assert "cut off at 9 of 21 evaluations in default-dddd (a rerun resumes)" in text


def test_stage_two_conditions_alone_say_their_baseline_is_left_out(tmp_path):
  """--conditions pre-trained on an empty folder: the baseline is not called, so nothing of
  the stage-2 condition can train in this call (the plan says so instead of failing)."""
  text = describe([SECTIONS["representation"]], ["hopper"], _settings(tmp_path),
                  only=("pre-trained",))
  (line,) = [x for x in text.splitlines() if x.startswith("  after the baseline:")]
  assert "[representation:pre-trained]" in line
  assert line.endswith("its baseline ('baseline') is not finished and not in --conditions: it "
                       "cannot train in this call")
  assert "0 program(s) to train" in text


def test_the_command_line_plan_trains_and_writes_nothing(tmp_path, capsys):
  out = tmp_path / "study"
  assert main(["termination", "--robots", "ant", "--seeds", "5", "--budget", str(BUDGET),
               "--out", str(out), "--plan"]) == 0
  text = capsys.readouterr().out
  assert "ant: 1 program(s) to train" in text
  assert "2 condition(s) x 5 seed(s) = 10 runs, 100000 agent steps" in text
  assert not out.exists()


def test_plan_items_name_each_robot_s_own_sections(tmp_path, capsys):
  """study.sh's PLAN as one call: Hopper's termination (its baseline + infinite bootstrap) and
  Walker2D's control frequency (its baseline, AR 2-4 held), not Hopper's control frequency nor
  Walker2D's termination; bad items are refused by name."""
  from envdesign_jax.robots import ROBOTS
  from envdesign_jax.study.sections import parse_items
  secs, robots = parse_items("hopper=termination walker2d=control_frequency,termination "
                             "ant=termination", ROBOTS)
  assert [x.name for x in secs] == ["termination", "control_frequency"]
  assert robots == {"termination": ["hopper", "walker2d", "ant"],
                    "control_frequency": ["walker2d"]}
  out = tmp_path / "study"
  assert main(["hopper=termination walker2d=control_frequency", "--seeds", "5", "--budget",
               str(BUDGET), "--out", str(out), "--plan"]) == 0
  text = capsys.readouterr().out
  assert "plan: termination, control_frequency;" in text
  train = [x for x in text.splitlines() if x.startswith(("hopper:", "walker2d:", "ant:"))
           or x.startswith("  train:")]
  assert [x.split(" [")[1].split("]")[0] if "[" in x else x.split(":")[0] for x in train] == [
      "hopper", "termination:time limit terminal, termination:infinite bootstrap",
      "walker2d", "control_frequency:AR=1",
      "control_frequency:AR=2, control_frequency:AR=3, control_frequency:AR=4"]
  assert not out.exists()
  for bad, why in [("hopper", "expected ROBOT=SECTION"), ("robbie=isd", "unknown robot 'robbie'"),
                   ("hopper=nope", "unknown section"), ("hopper=isd hopper=isd,termination",
                                                        "hopper isd is named twice")]:
    with pytest.raises(ValueError, match=why):
      parse_items(bad, ROBOTS)
  with pytest.raises(SystemExit):
    main(["hopper=termination", "--robots", "ant", "--out", str(out), "--plan"])
  assert "give one or the other" in capsys.readouterr().err
  with pytest.raises(SystemExit):          # a budget below the preset's 2000 random steps
    main(["termination", "--preset", "small", "--budget", "1500", "--hidden", "8,8", "--plan"])
  assert ("got 2000: the TD3 settings are --preset small's, with --budget 1500, --hidden 8,8 "
          "given; set the others with --budget, --start-steps") in capsys.readouterr().err


def _timed(out, robot, name, us, compile_s, device="NVIDIA H100 80GB HBM3", max_repeat=0,
           action_repeat=1, ahead_s=None):
  """A folder of another seed set (so no job of the plan is in it) with a timing.json as
  train_run writes it."""
  d = os.path.join(out, "runs", robot, name)
  os.makedirs(d)
  with open(os.path.join(d, "config.json"), "w") as f:
    json.dump({"robot": robot, "seeds": [7], "env_kwargs": {}, "eval_kwargs": {},
               "curriculum": {}, "representation": None, "conditions": [{}],
               "td3": {**CONFIG.to_dict(), "max_repeat": max_repeat},
               "action_repeat": action_repeat}, f)
  with open(os.path.join(d, "timing.json"), "w") as f:
    json.dump({"us_per_training_step": us, "compile_s": compile_s, "periods_this_call": 20,
               "device": device, **({} if ahead_s is None else {"compile_ahead_s": ahead_s})},
              f)


def test_each_program_gets_a_gpu_estimate_from_the_gpu_runs_there(tmp_path):
  """Hopper's GPU timings: 2000 us an env step (AR 1), 1500 (held), 4400 an agent step of AR 2
  (2200 an env step): median 2000; compiles 60 and 90 (static: the largest, 90 s) and 150
  (held); a CPU's timing is left out. Over a finished baseline: no contacts (static: 90 s +
  100000 x 2000 us = 290 s), AR 2-4 held (150 + 200 = 350 s), phase and pre-trained (290 s
  each): 1220 s in all. Walker2D has no GPU timing."""
  _folder(tmp_path, "hopper", "default-x", 21)
  _timed(tmp_path, "hopper", "a", 2000.0, 60.0)
  _timed(tmp_path, "hopper", "b", 1500.0, 150.0, max_repeat=4)
  _timed(tmp_path, "hopper", "c", 4400.0, 90.0, device="NVIDIA H200", action_repeat=2)
  _timed(tmp_path, "hopper", "d", 20.0, 1.0, device="cpu")
  _timed(tmp_path, "hopper", "e", 9e9, 0.0, device="NVIDIA H200")
  os.remove(tmp_path / "runs" / "hopper" / "e" / "timing.json")     # a run cut before any
  # timings this cannot read are left out, not a crash; another robot's card is not named
  _timed(tmp_path, "hopper", "f", "fast", 1.0)
  _timed(tmp_path, "hopper", "g", 1.0, 1.0, device=None)
  _timed(tmp_path, "hopper", "h", 1.0, 1.0)
  (tmp_path / "runs" / "hopper" / "h" / "timing.json").write_text("[1, 2]")
  _timed(tmp_path, "ant", "a", 1.0, 1.0, device="NVIDIA A100")
  secs = [SECTIONS["representation"], SECTIONS["control_frequency"]]
  text = describe(secs, ["hopper", "walker2d"], _settings(tmp_path))
  lines = text.splitlines()
  assert [x.rsplit("; ", 1)[1] for x in lines if x.startswith("  ") and "min on" in x] == [
      "about 4.8 min on a GPU", "about 5.8 min on a GPU", "about 4.8 min on a GPU",
      "about 4.8 min on a GPU"]
  assert not any("min on a GPU" in x for x in lines[lines.index(next(
      x for x in lines if x.startswith("walker2d:"))):-2])
  assert lines[-1].startswith("GPU estimate: at most 20.3 min for the programs of hopper (")
  assert "on NVIDIA H100 80GB HBM3, NVIDIA H200;" in lines[-1]
  assert lines[-1].endswith("; none for walker2d: no GPU timing of it there")
  # Hopper alone, its baseline finished with checkpoints: every program can train, so the
  # call's layout is estimated too: no contacts compiles first (90 s) and trains (200 s; the
  # held program compiles meanwhile, 150 s), held trains 290-490 s; phase and pre-trained
  # (baseline finished before the call: none compiles in the first pass) compile: phase
  # 490-580 s, trains 580-780 s while pre-trained compiles (90 s); pre-trained 780-980 s
  os.makedirs(tmp_path / "runs" / "hopper" / "default-x" / "checkpoints")
  *_, last, call = describe(secs, ["hopper"], _settings(tmp_path)).splitlines()
  # MAX_MIN 17 + 1; 1080 s + 40 s of reports waited in three calls (500 + 540 + 80);
  # 180 + 1120 + 3 x 20 s
  assert call.startswith("device call: MAX_MIN=18 (a minute over the estimate), 3 study.sh "
                         "call(s), about 1360 s of the session's device budget")
  assert last.startswith("GPU estimate: about 16.3 min as one call trains them, in this "
                         "order, each compile but the first behind the training before it; "
                         "at most 20.3 min for the programs of hopper (")
  # with only a CPU's timings there is no estimate, and it says so
  other = tmp_path / "cpu_only"
  _timed(other, "hopper", "d", 20.0, 1.0, device="cpu")
  assert describe(secs, ["hopper"], _settings(other)).splitlines()[-1] == (
      f"GPU estimate: none (no run folder of hopper under {other} was trained on a GPU)")


def test_timings_from_another_folder_and_its_errors(tmp_path, capsys):
  """--timings-from DIR estimates a plan over a folder that holds no GPU run from DIR's; it is
  refused without --plan, and where DIR has no runs/ folder."""
  out, timed = tmp_path / "out", tmp_path / "timed"
  os.makedirs(out)
  _timed(timed, "hopper", "a", 2000.0, 90.0)
  assert main(["hopper=termination", "--seeds", "5", "--budget", str(BUDGET), "--out", str(out),
               "--plan", "--timings-from", str(timed)]) == 0
  *_, last, call = capsys.readouterr().out.splitlines()
  # one static program: compile 90 s + 200 s; MAX_MIN 6, 180 + 360 + 40 (reports) + 20 s
  assert last.startswith("GPU estimate: about 4.8 min as one call trains them")
  assert f"from the GPU runs under {timed} on" in last
  assert "MAX_MIN=6 (a minute over the estimate), 1 study.sh call(s), about 600 s" in call
  # isd's 8 kappas are one program too, and its cross-test adds a minute after MAX_MIN
  assert main(["hopper=isd", "--seeds", "5", "--budget", str(BUDGET), "--out", str(out),
               "--plan", "--timings-from", str(timed)]) == 0
  call = capsys.readouterr().out.splitlines()[-1]
  assert "MAX_MIN=6 (a minute over the estimate), 1 study.sh call(s), about 660 s of the " \
         "session's device budget with a fresh machine's start and 1 cross-test(s)" in call
  for argv, why in (([], "is for --plan's estimates: give --plan too"),
                    (["--plan"], "no runs/ folder there")):
    with pytest.raises(SystemExit):
      main(["hopper=termination", "--out", str(out), "--timings-from",
            str(tmp_path / ("timed" if not argv else "nowhere")), *argv])
    assert why in capsys.readouterr().err


def test_a_robot_s_own_compiles_come_first(tmp_path):
  """A program's compile is the largest of its robot's own (of its kind), else of any robot's:
  Walker2D 30 s and Hopper 90 s (static), so Walker2D's 100k at 2000 us is 30 + 200 s, Ant's
  (no compile of its own) 90 + 200 s, and a held program of Walker2D (no held compile
  anywhere) the largest static one, 90 + 200 s."""
  _timed(tmp_path, "walker2d", "w", 2000.0, 30.0)
  _timed(tmp_path, "hopper", "h", 2000.0, 90.0)
  _timed(tmp_path, "ant", "a", 2000.0, 0.0)            # compiled ahead: no compile recorded
  t = gpu_timings(str(tmp_path))
  assert t.robot_compile_s == {("walker2d", False): [30.0], ("hopper", False): [90.0]}
  assert t.minutes("walker2d", BUDGET, False) == pytest.approx(230 / 60)
  assert t.minutes("hopper", BUDGET, False) == pytest.approx(290 / 60)
  assert t.minutes("ant", BUDGET, False) == pytest.approx(290 / 60)
  assert t.minutes("walker2d", BUDGET, True) == pytest.approx(290 / 60)
  # the call's layout too: Walker2D compiles 0-30 s, trains 30-230 s
  assert t.as_called([Program("walker2d", BUDGET)], []) == pytest.approx(230 / 60)


def test_conditions_may_write_a_space_as_an_underscore(tmp_path, capsys):
  """--conditions baseline,no_contacts,joint_positions,pre-trained over Hopper's and
  Walker2D's representation (one EXTRA for a device call's every PLAN item: no spaces): the
  names of the sections (no contacts, joint positions), so Hopper's phase is left out and the
  rest is planned; an unknown name is still refused."""
  from envdesign_jax.study.runner import check_conditions
  sec = [SECTIONS["representation"]]
  assert check_conditions(sec, ["walker2d"], BUDGET, ("no_contacts", "joint_positions")) == (
      "no contacts", "joint positions")
  with pytest.raises(ValueError, match=r"unknown condition\(s\) \['no_contact'\]"):
    check_conditions(sec, ["walker2d"], BUDGET, ("no_contact",))
  assert main(["hopper=representation walker2d=representation", "--seeds", "5", "--budget",
               str(BUDGET), "--out", str(tmp_path), "--plan", "--conditions",
               "baseline,no_contacts,joint_positions,pre-trained"]) == 0
  text = capsys.readouterr().out
  assert "phase" not in text
  for want in ("[representation:baseline, representation:no contacts]",
               "[representation:joint positions]", "[representation:pre-trained]"):
    assert want in text
  assert text.count("[representation:pre-trained]: its baseline trains first") == 2


def test_a_pretrained_program_is_early_unless_the_last_program_trains_its_baseline(tmp_path):
  """--plan's call order for representation on Walker2D then Hopper (nothing trained): the
  first pass trains Walker2D's baseline (+ no contacts), its joint positions, then Hopper's
  baseline (+ no contacts); Walker2D's pre-trained program compiles beside Hopper's training
  (its baseline finished before: resolve.early_actor_stages), Hopper's phase too (a stand-in
  period: stage2_ahead), Hopper's pre-trained not (the last program trains its baseline)."""
  from envdesign_jax.study.jobs import group_jobs, standin_job
  from envdesign_jax.study.plan import _as_called
  from envdesign_jax.study.runner import _plan
  from envdesign_jax.study.train import _program
  s, sec = _settings(tmp_path), [SECTIONS["representation"]]
  entries = _plan(sec, ["walker2d", "hopper"], s)
  waiting = {_program(g) for g in group_jobs([standin_job(e.robot, e.cond, CONFIG)
                                               for e in entries if e.job is None])}
  first, second = _as_called(entries, entries, sec, s, None, waiting)
  assert [p.robot for p in first] == ["walker2d", "walker2d", "hopper"]
  got = {(p.robot, p.early) for p in second}
  assert len(second) == 3 and got == {("walker2d", True), ("hopper", True), ("hopper", False)}
  # Hopper alone: its pre-trained program reads the actor of the last program's baseline
  alone = _plan(sec, ["hopper"], s)
  _, second = _as_called(alone, alone, sec, s, None, waiting)
  assert sorted(p.early for p in second) == [False, True]             # pre-trained, phase


def test_a_condition_may_be_named_for_one_robot(tmp_path, capsys):
  """ROBOT:NAME in --conditions trains that condition on that robot only (one device call,
  each PLAN item its own conditions): Hopper's pre-trained and Walker2D's joint positions, and
  neither Walker2D's pre-trained nor any phase; a robot that the call does not run, or a
  condition that robot has not, is refused by name."""
  from envdesign_jax.study.runner import check_conditions
  sec = [SECTIONS["representation"]]
  robots = {"representation": ["hopper", "walker2d"]}
  assert check_conditions(sec, robots, BUDGET, ("baseline", "hopper:pre-trained",
                                                "walker2d:joint_positions")) == (
      "baseline", "hopper:pre-trained", "walker2d:joint positions")
  with pytest.raises(ValueError, match=r"robot 'ant' is not in this call.*\['hopper', "
                     r"'walker2d'\]"):
    check_conditions(sec, robots, BUDGET, ("ant:pre-trained",))
  with pytest.raises(ValueError, match=r"unknown condition 'phase' of walker2d"):
    check_conditions(sec, robots, BUDGET, ("walker2d:phase",))
  assert main(["hopper=representation walker2d=representation", "--seeds", "5", "--budget",
               str(BUDGET), "--out", str(tmp_path), "--plan", "--conditions",
               "baseline,hopper:pre-trained,walker2d:joint_positions"]) == 0
  text = capsys.readouterr().out
  hopper, walker = text.split("\nhopper:")[1].split("\nwalker2d:")
  assert "[representation:pre-trained]: its baseline trains first" in hopper
  assert "joint positions" not in hopper and "phase" not in hopper
  assert "[representation:joint positions]" in walker
  assert "pre-trained" not in walker.split("\nin all:")[0]


def test_a_compile_beside_a_run_is_laid_out_by_those_recorded(tmp_path):
  """timing.json's compile_ahead_s (study.train: a compile made beside a training run, 1.9-2x
  one in front on an H100) sets how long the programs that compile ahead take: Hopper 2000 us
  an env step, 90 s in front, 300 s beside: h compiles 0-90, trains 90-290; the next compiles
  90-390 and trains 390-590 (490 s by the compile in front, as before any was recorded). Ant,
  with none recorded beside, keeps its own compile in front there."""
  _timed(tmp_path, "hopper", "a", 2000.0, 90.0)
  _timed(tmp_path, "hopper", "b", 2000.0, 0.0, ahead_s=300.0)
  _timed(tmp_path, "ant", "c", 3000.0, 60.0)
  t = gpu_timings(str(tmp_path))
  assert t.robot_ahead_s == {("hopper", False): [300.0]}
  assert t.robot_compile_s == {("hopper", False): [90.0], ("ant", False): [60.0]}
  h, ant = Program("hopper", BUDGET), Program("ant", BUDGET)
  assert t.as_called([h, h], []) == pytest.approx(590 / 60)
  assert dataclasses.replace(t, robot_ahead_s={}).as_called([h, h], []) == pytest.approx(490 / 60)
  # h 0-90 compile, 90-290 train; Ant compiles 90-150 (its own 60 s), trains 290-590
  assert t.as_called([h, ant], []) == pytest.approx(590 / 60)
  assert t.minutes("hopper", BUDGET, False) == pytest.approx(290 / 60)   # one program: in front

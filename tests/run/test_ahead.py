"""Compiling a run's program ahead (run.ahead): the train_run that follows finds it compiled
and trains exactly as one that compiled itself; the study compiles each next program while one
trains, with the arguments that program's train_run gets."""
from __future__ import annotations

import dataclasses
import json
import os
import threading
import time

import jax
import pandas as pd

from envdesign_jax.run import ahead as run_ahead
from envdesign_jax.run import programs, train_run
from envdesign_jax.study import Settings
from envdesign_jax.study import train as study_train
from envdesign_jax.study.jobs import folder_name, group_jobs, make_job
from envdesign_jax.study.sections import Condition
from envdesign_jax.td3 import TD3Config
from tests.helpers.runs import RUN_CFG, RUN_KW
from tests.helpers.toy_envs import make_toy


def _timing(d) -> dict:
  with open(os.path.join(d, "timing.json")) as f:
    return json.load(f)


def _forget(config):
  """Drops the process's programs of ``config`` (one no other test uses), so that the next
  run of it compiles again."""
  for key in [k for k in programs._PROGRAMS if k[2] == config]:
    del programs._PROGRAMS[key]


def test_a_run_compiled_ahead_trains_as_one_that_compiled_itself(tmp_path):
  cfg = dataclasses.replace(RUN_CFG, hidden_sizes=(8, 8))     # a program of this test's own
  env = make_toy("point_mass")
  _forget(cfg)
  ref = train_run(env, cfg, run_dir=str(tmp_path / "own"), **RUN_KW)
  assert _timing(tmp_path / "own")["compile_s"] > 0
  with open(tmp_path / "own" / "config.json") as f:
    own = json.load(f)
  assert (own["asset"], own["env"]) == (None, None)    # a toy env object: physics not known
  _forget(cfg)
  # other values of the traced factors than the run's, one left out (its default): the same
  # program (study.train.stage2_ahead compiles a phase program with a stand-in period so, and a
  # period found equal to the env's default is left out of its job's condition)
  kw = {"seeds": RUN_KW["seeds"], "conditions": [{}, {"action_scale": 0.3}]}
  assert kw["conditions"] != RUN_KW["conditions"]
  # on another thread, as the study does it
  took = []
  t = threading.Thread(target=lambda: took.append(run_ahead.compile_ahead(env, cfg, **kw)))
  t.start()
  t.join()
  assert took[0] > 0
  assert run_ahead.compile_ahead(env, cfg, **kw) == 0.0      # compiled once
  # the init and step-0 evaluation programs were compiled ahead too: the run never reaches the
  # jitted functions, which would compile them now
  _, prog = programs.get_program(env, None, cfg)

  def not_here(*_):
    raise AssertionError("compiled at the run's start, not ahead")
  prog._init = prog._evaluate = prog._period = not_here
  logs = []
  got = train_run(env, cfg, run_dir=str(tmp_path / "early"), **{**RUN_KW, "log": logs.append})
  assert _timing(tmp_path / "early")["compile_s"] == 0.0
  assert any("training program compiled already (compiled ahead" in x for x in logs)
  _forget(cfg)                                # the patched program serves no other run
  pd.testing.assert_frame_equal(ref.curves, got.curves)     # bit for bit (on the CPU)


def test_the_study_compiles_the_next_program_while_one_trains(tmp_path, monkeypatch):
  """Three programs (AR = 1, 2, 3): program k + 1 compiles WHILE program k trains (the fake
  train_run of program k waits for that compile to begin), not before program k's first
  evaluation (its own compile done: two compiles at once are slower, study.train._Begin), with
  program k + 1's own train_run arguments, and is waited for before it trains; nothing is
  compiled after the last."""
  events, begun = [], {k: threading.Event() for k in (1, 2, 3)}

  def fake_compile(env, config, seeds, env_kwargs=None, conditions=None, representation=None):
    ar = (env_kwargs or {}).get("action_repeat", 1)
    events.append(("compile", ar, (env, config, tuple(seeds), str(conditions), representation)))
    begun[ar].set()
    time.sleep(0.5)               # a compile takes time: its train_run must wait for it
    events.append(("compiled", ar))
    return 1.5

  def fake_train(robot, config, seeds, path, env_kwargs=None, conditions=None,
                 representation=None, **kw):
    ar = (env_kwargs or {}).get("action_repeat", 1)
    # the next compile waits for this run's own (its step-0 evaluation: progress_fn)
    alone = ar == 3 or not begun[ar + 1].wait(timeout=0.3)
    kw.get("progress_fn", lambda *_: None)(0, {})
    overlapped = alone and (ar == 3 or begun[ar + 1].wait(timeout=60))
    events.append(("train", ar, (robot, config, tuple(seeds), str(conditions), representation),
                   overlapped))
    return type("R", (), {"finished": True})()
  monkeypatch.setattr(run_ahead, "compile_ahead", fake_compile)
  monkeypatch.setattr(study_train, "train_run", fake_train)
  cfg = TD3Config(total_steps=600, start_steps=300, eval_every=300)
  logs = []
  s = Settings(cfg, (0, 1), str(tmp_path), log=logs.append, compile_ahead=True)
  conds = [Condition(f"AR={k}", {"action_repeat": k}) for k in (1, 2, 3)]   # 3 static programs
  status = study_train.train_jobs([make_job("hopper", c, cfg) for c in conds], s)
  assert list(status.values()) == ["finished"] * 3
  trains = [e for e in events if e[0] == "train"]
  compiles = {e[1]: e[2] for e in events if e[0] == "compile"}
  assert [e[1] for e in trains] == [1, 2, 3] and all(e[3] for e in trains)
  assert sorted(compiles) == [2, 3]                          # none for the first, none after
  assert all(compiles[e[1]] == e[2] for e in trains[1:])     # train_run's own arguments
  for k in (2, 3):          # its compile ended before it trained (waited for)
    assert events.index(("compiled", k)) < events.index(trains[k - 1])
  assert sum("compiled ahead in 1.5 s" in x for x in logs) == 2
  # off: nothing compiles ahead
  events.clear()
  s.compile_ahead, s.out = False, str(tmp_path / "off")
  study_train.train_jobs([make_job("hopper", c, cfg) for c in conds], s)
  assert [e[0] for e in events] == ["train"] * 3


def test_the_study_command_line_switches_it():
  from envdesign_jax.study.__main__ import build_parser, settings_from_args
  p = build_parser()
  got = {v: settings_from_args(p.parse_args(["termination", "--compile-ahead", v])).compile_ahead
         for v in ("auto", "on", "off")}
  assert got == {"auto": None, "on": True, "off": False}
  assert settings_from_args(p.parse_args(["termination"])).compile_ahead is None
  # auto: on a GPU/TPU, not on a CPU
  assert Settings(TD3Config(), (0,), "x").ahead() is (jax.default_backend() != "cpu")


def test_a_phase_program_compiles_before_its_baseline_is_trained(tmp_path, monkeypatch):
  """Hopper's representation on a GPU: the phase condition's program (its period a traced
  factor) compiles with a stand-in period WHILE the baseline trains, and the phase run that
  the trained baseline's period makes finds it compiled (no second compile); the pre-trained
  one, whose program holds the baseline's actor, is not compiled ahead. A finished baseline,
  or --conditions without phase, compiles nothing so."""
  from envdesign_jax.study.jobs import PERIOD_STANDIN, standin_job
  from envdesign_jax.study.runner import _plan
  from envdesign_jax.study.sections import SECTIONS
  events, begun = [], threading.Event()

  def fake_compile(env, config, seeds, env_kwargs=None, conditions=None, representation=None):
    events.append(("compile", dict(env_kwargs or {}), str(conditions)))
    begun.set()
    time.sleep(0.3)
    return 2.5

  def fake_train(robot, config, seeds, path, env_kwargs=None, conditions=None, **kw):
    phase = bool((env_kwargs or {}).get("phase"))
    alone = phase or not begun.wait(timeout=0.3)      # nothing compiles before progress_fn
    kw.get("progress_fn", lambda *_: None)(0, {})
    events.append(("train", phase, str(conditions), phase or (alone and begun.wait(timeout=60))))
    return type("R", (), {"finished": True})()
  monkeypatch.setattr(run_ahead, "compile_ahead", fake_compile)
  monkeypatch.setattr(study_train, "train_run", fake_train)
  cfg = TD3Config(total_steps=600, start_steps=300, eval_every=300)
  logs = []
  s = Settings(cfg, (0, 1), str(tmp_path), log=logs.append, compile_ahead=True)
  rep = [SECTIONS["representation"]]
  entries = _plan(rep, ["hopper"], s)
  then = study_train.stage2_ahead(entries, rep, s)
  phase = next(e.cond for e in entries if e.cond.name == "phase")
  assert then == [[standin_job("hopper", phase, cfg)]]
  assert dict(then[0][0].traced) == {"phase_period": PERIOD_STANDIN}
  assert study_train.stage2_ahead(entries, rep, s, only=("baseline", "pre-trained")) == []
  # phase named, but not its baseline: this call cannot train the phase run
  assert study_train.stage2_ahead(entries, rep, s, only=("no contacts", "phase")) == []
  a = run_ahead.Ahead()
  stage1 = [e.job for e in entries if e.job is not None]       # baseline + no contacts
  study_train.train_jobs(stage1, s, ahead=a, then=then)
  found = make_job("hopper", dataclasses.replace(
      phase, options={**phase.options, "phase_period": 0.83}), cfg)
  study_train.train_jobs([found], s, ahead=a)
  a.close()
  assert [e[0] for e in events] == ["compile", "train", "train"]
  compiles = [e for e in events if e[0] == "compile"]
  trains = [e for e in events if e[0] == "train"]
  assert len(compiles) == 1 and compiles[0][1] == {"phase": True}
  assert compiles[0][2] == str([{"phase_period": PERIOD_STANDIN}])
  assert trains[0][1] is False and trains[0][3] is True          # overlapped the baseline
  assert trains[1][1] is True and trains[1][2] == str([{"phase_period": 0.83}])
  assert sum("compiled ahead in 2.5 s" in x for x in logs) == 1
  # once the baseline is finished, nothing is compiled ahead of it
  d = os.path.join(tmp_path, "runs", "hopper", folder_name(group_jobs(stage1)[0], cfg, (0, 1)))
  os.makedirs(d)
  with open(os.path.join(d, "config.json"), "w") as f:
    json.dump({**stage1[0].record(cfg, (0, 1)),
               "conditions": [dict(j.traced) for j in stage1]}, f)
  labels = ["default", "contact_flags=0.0"]
  pd.DataFrame([{"env_steps": 300 * i, "seed": sd, "condition": c, "test_return": 1.0}
                for i in range(3) for c in labels for sd in (0, 1)]).to_csv(
      os.path.join(d, "curves.csv"), index=False)
  assert study_train.stage2_ahead(_plan(rep, ["hopper"], s), rep, s) == []


def test_the_last_program_asks_what_to_compile_beside_it_when_it_begins(tmp_path, monkeypatch):
  """``then`` given as a function (runner._early: stage2_ahead + early_actor_stages) is asked
  once, when the pass's last program begins (after the programs before it trained: a baseline
  they finished can be read then), and what it gives compiles while that program trains."""
  events = []

  def fake_compile(env, config, seeds, env_kwargs=None, conditions=None, representation=None):
    events.append(("compile", (env_kwargs or {}).get("action_repeat", 1)))
    return 0.5

  def fake_train(robot, config, seeds, path, env_kwargs=None, **kw):
    events.append(("train", (env_kwargs or {}).get("action_repeat", 1)))
    kw.get("progress_fn", lambda *_: None)(0, {})
    return type("R", (), {"finished": True})()
  monkeypatch.setattr(run_ahead, "compile_ahead", fake_compile)
  monkeypatch.setattr(study_train, "train_run", fake_train)
  cfg = TD3Config(total_steps=600, start_steps=300, eval_every=300)
  s = Settings(cfg, (0, 1), str(tmp_path), log=None, compile_ahead=True)
  job = {k: make_job("hopper", Condition(f"AR={k}", {"action_repeat": k}), cfg) for k in (1, 2, 3)}

  def then():
    events.append(("asked",))
    return [[job[3]]]
  a = run_ahead.Ahead()
  study_train.train_jobs([job[1], job[2]], s, ahead=a, then=then)
  study_train.train_jobs([job[3]], s, ahead=a)
  a.close()
  assert events.count(("asked",)) == 1
  assert events.index(("train", 1)) < events.index(("asked",)) < events.index(("train", 2))
  assert ("compile", 3) in events and events.index(("compile", 3)) < events.index(("train", 3))
  assert [e for e in events if e[0] == "compile"] == [("compile", 2), ("compile", 3)]


def test_a_program_compiled_ahead_records_that_compile_in_its_timing(tmp_path, monkeypatch):
  """The program that compiled beside the one before it gets compile_ahead_s (the seconds
  Ahead's compile took) in the timing.json its train_run wrote (compile_s 0 there); the first,
  which compiled itself, gets none, and neither does a timing.json left by an earlier call."""
  def fake_compile(env, config, seeds, env_kwargs=None, conditions=None, representation=None):
    return 2.5

  def fake_train(robot, config, seeds, path, env_kwargs=None, **kw):
    kw.get("progress_fn", lambda *_: None)(0, {})
    ar = (env_kwargs or {}).get("action_repeat", 1)
    if ar != 3:                     # AR 3 trains nothing: its old timing.json stays
      os.makedirs(path, exist_ok=True)
      with open(os.path.join(path, "timing.json"), "w") as f:
        json.dump({"compile_s": 0.0 if ar == 2 else 40.0, "periods_this_call": 2}, f)
    return type("R", (), {"finished": True})()
  monkeypatch.setattr(run_ahead, "compile_ahead", fake_compile)
  monkeypatch.setattr(study_train, "train_run", fake_train)
  cfg = TD3Config(total_steps=600, start_steps=300, eval_every=300)
  s = Settings(cfg, (0, 1), str(tmp_path), log=None, compile_ahead=True)
  jobs = [make_job("hopper", Condition(f"AR={k}", {"action_repeat": k}), cfg) for k in (1, 2, 3)]
  paths = [study_train._folder_for([j], s) for j in jobs]
  os.makedirs(paths[2])
  old = {"compile_s": 0.0, "periods_this_call": 2}
  with open(os.path.join(paths[2], "timing.json"), "w") as f:
    json.dump(old, f)
  os.utime(os.path.join(paths[2], "timing.json"), (time.time() - 60, time.time() - 60))
  study_train.train_jobs(jobs, s)
  assert _timing(paths[0]) == {"compile_s": 40.0, "periods_this_call": 2}
  assert _timing(paths[1]) == {"compile_s": 0.0, "periods_this_call": 2, "compile_ahead_s": 2.5}
  assert _timing(paths[2]) == old

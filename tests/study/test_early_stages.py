"""What compiles beside the first pass's last program on a GPU: the pre-trained programs whose
baseline is finished by then (resolve.early_actor_stages), the phase stand-ins taken when the
call begins (runner._early), and an error finding them stops no training (train._then)."""
from __future__ import annotations

import json
import os
import types

from envdesign_jax.study import SECTIONS, Settings
from envdesign_jax.study.jobs import folder_name, make_job
from envdesign_jax.study.resolve import early_actor_stages, resolve_entries
from envdesign_jax.study.runner import _plan
from tests.helpers.study_folders import SEEDS, TINY
from tests.helpers.study_folders import checkpoint as _checkpoint
from tests.helpers.study_folders import run_folder as _folder
from tests.helpers.study_folders import settings as _settings


def test_a_pretrained_program_whose_baseline_finished_is_compiled_early(tmp_path):
  """early_actor_stages (what the first pass's last program compiles ahead beside its
  training): the pre-trained job once its baseline is finished with its last checkpoint, as the
  second pass will make it; nothing while the baseline is to train, once the pre-trained run is
  finished, or where --conditions leaves it out. The call's own entries are left unresolved."""
  sec = [SECTIONS["representation"]]
  s = _settings(tmp_path)
  entries = _plan(sec, ["hopper"], s)
  pre = next(e for e in entries if e.cond.name == "pre-trained")
  assert early_actor_stages(entries, sec, s) == []                  # no baseline yet
  base = _folder(tmp_path, "default-aaaa", 3, returns=lambda c, seed, i: 5.0 * seed)
  assert early_actor_stages(entries, sec, s) == []                  # no checkpoint 2
  _checkpoint(base, 2, "{}")
  got = early_actor_stages(entries, sec, s)
  assert len(got) == 1 and len(got[0]) == 1
  assert got[0][0].representation == f"{os.path.abspath(base)}:1@2"     # the best seed, 1
  assert pre.job is None and pre.note == ""                         # entries untouched
  again = _plan(sec, ["hopper"], s)
  resolve_entries(again, sec, s)                     # the second pass's job: the same program
  assert next(e for e in again if e.cond.name == "pre-trained").job == got[0][0]
  assert early_actor_stages(entries, sec, s, only=("baseline", "phase")) == []
  _folder(tmp_path, folder_name(got[0], TINY, SEEDS), 3, got[0][0].record(TINY, SEEDS))
  assert early_actor_stages(entries, sec, s) == []                  # finished already


def test_the_last_program_compiles_the_phase_of_a_baseline_trained_earlier_in_the_pass(tmp_path):
  """runner._early: the phase stand-ins are taken when the call begins (their baselines are to
  train), so a baseline that finishes earlier in the first pass keeps its phase program among
  what the pass's last program compiles beside it, with its pre-trained program then."""
  from envdesign_jax.study.jobs import standin_job
  from envdesign_jax.study.runner import _early
  sec = [SECTIONS["representation"]]
  s = _settings(tmp_path)
  entries = _plan(sec, ["hopper"], s)
  then = _early(entries, sec, s, None)
  base = _folder(tmp_path, "default-aaaa", 3)          # the baseline trains ...
  _checkpoint(base, 2, "{}")
  got = then()                                         # ... then the last program begins
  phase = next(e.cond for e in entries if e.cond.name == "phase")
  assert [standin_job("hopper", phase, TINY)] in got
  assert [g[0].representation for g in got if g[0].representation] == [f"{base}:0@2"]


def test_an_error_finding_the_early_programs_stops_no_training(tmp_path, monkeypatch):
  """train_jobs asks ``then`` outside any program's try: an error there is logged and nothing
  compiles early; the program still trains."""
  from envdesign_jax.study import train as study_train
  trained, logs = [], []
  monkeypatch.setattr(study_train, "train_run", lambda robot, config, seeds, path, **kw:
                      trained.append(path) or types.SimpleNamespace(finished=True))

  def then():
    raise json.JSONDecodeError("broken stages.json", "", 0)
  s = Settings(TINY, SEEDS, str(tmp_path), log=logs.append, compile_ahead=True)
  job = make_job("hopper", next(c for c in SECTIONS["representation"].conditions("hopper", 400)
                                if c.name == "baseline"), TINY)
  assert list(study_train.train_jobs([job], s, then=then).values()) == ["finished"]
  assert len(trained) == 1 and any("nothing compiled beside the last program" in x and
                                   "broken stages.json" in x for x in logs)

"""A pre-trained representation names its source actor by an absolute path, but a results tree
gets moved or copied (without checkpoints, as results/ holds it): the actor is compared by the
source folder's name, seed and step (run.representation.actor_key), the source folder is found
again beside a moved run (relocate), and the study pins the finished baseline's last
checkpoint from its config, so a copy without checkpoints still finds its finished runs."""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import types

import pytest

from envdesign_jax.run.folder import identity_diff
from envdesign_jax.run.representation import actor_key, check_pinned, relocate, same_actor
from envdesign_jax.study import SECTIONS, Settings
from envdesign_jax.study import train as study_train
from envdesign_jax.study.jobs import folder_name, locate, make_job, read_folder
from envdesign_jax.study.resolve import _baseline_actor, resolve_entries
from envdesign_jax.study.runner import _plan, collect
from envdesign_jax.study.stages import best_seed
from tests.helpers.study_folders import SEEDS, TINY
from tests.helpers.study_folders import checkpoint as _checkpoint
from tests.helpers.study_folders import run_folder as _folder
from tests.helpers.study_folders import settings as _settings

PRE = next(c for c in SECTIONS["representation"].conditions("hopper", 400)
           if c.name == "pre-trained")



def _info(base, seed=1):
  """_baseline_info's answer for the finished baseline in ``base``."""
  ref = next(c for c in SECTIONS["representation"].conditions("hopper", 400)
             if c.name == "baseline")
  return {"folder": os.path.basename(base), "seed": seed, "job": make_job("hopper", ref, TINY),
          "run": read_folder(base)}


def test_the_actor_is_compared_by_folder_name_seed_and_step():
  assert actor_key("/a/runs/hopper/default-aaaa:1@2") == ("default-aaaa", 1, 2)
  assert actor_key("/a/runs/hopper/default-aaaa/:1@2") == ("default-aaaa", 1, 2)
  assert actor_key(None) is None
  old = {"robot": "hopper", "representation": "/then/runs/hopper/default-aaaa:1@2"}
  assert identity_diff(old, {**old, "representation": "/now/runs/hopper/default-aaaa:1@2"}) == []
  for other in ("/now/runs/hopper/default-aaaa:0@2", "/now/runs/hopper/default-aaaa:1@1",
                "/now/runs/hopper/default-bbbb:1@2", None):
    assert identity_diff(old, {**old, "representation": other}) == ["representation"]


def test_a_moved_source_folder_is_found_beside_the_run(tmp_path):
  base = _folder(tmp_path, "default-aaaa", 3)
  run = os.path.join(tmp_path, "runs", "hopper", "default+representation-bbbb")
  assert relocate("/gone/runs/hopper/default-aaaa:1@2", run) == f"{base}:1@2"
  kept = f"{base}:1@2"                    # a recorded path that still holds the run stays
  assert relocate(kept, "/anywhere/else/run") == kept
  assert relocate("/gone/runs/hopper/default-zzzz:1@2", run) == \
      "/gone/runs/hopper/default-zzzz:1@2"           # nothing of that name: as recorded


def test_a_pinned_step_without_its_checkpoint_is_named(tmp_path):
  base = _folder(tmp_path, "default-aaaa", 3)
  with pytest.raises(ValueError, match=r"default-aaaa' has no checkpoint 2 \(it has none\)"):
    check_pinned(f"{base}:1@2")
  assert not os.path.exists(os.path.join(base, "checkpoints"))   # nothing made in the folder


def _record(spec):
  return {"robot": "hopper", "td3": TINY.to_dict(), "seeds": list(SEEDS), "env_kwargs": {},
          "eval_kwargs": {}, "curriculum": {}, "representation": spec}


def test_a_finished_pretrained_run_trained_elsewhere_is_its_job(tmp_path):
  base = _folder(tmp_path, "default-aaaa", 3)
  # the pre-trained run as it was recorded where it trained, then moved here with its baseline
  then = make_job("hopper", dataclasses.replace(
      PRE, representation="/somewhere/else/runs/hopper/default-aaaa:1@2"), TINY)
  name = folder_name([then], TINY, SEEDS)
  _folder(tmp_path, name, 3, then.record(TINY, SEEDS))
  s = _settings(tmp_path)
  job, why, shown = _baseline_actor(s, "hopper", _info(base), dict(PRE.options), PRE)
  assert why == "" and shown is None
  assert job.representation == f"{base}:1@2"                # no checkpoint asked for
  found = locate(job, s.out, s.config, s.seeds)
  assert found is not None and found.finished and os.path.basename(found.path) == name
  assert folder_name([job], TINY, SEEDS) == name        # the same folder wherever it lies


def test_no_finished_run_and_no_checkpoint_waits_with_the_reason(tmp_path):
  base = _folder(tmp_path, "default-aaaa", 3)
  # an unfinished run on that actor, and a finished one on another seed, do not count
  _folder(tmp_path, "default+representation-bbbb", 2, _record(f"{base}:1@2"))
  _folder(tmp_path, "default+representation-cccc", 3, _record(f"{base}:0@2"))
  s = _settings(tmp_path)
  job, why, shown = _baseline_actor(s, "hopper", _info(base), dict(PRE.options), PRE)
  assert job is None
  assert "cannot be read" in why and "has no checkpoint 2" in why and "default-aaaa" in why
  # the folder named as the status tables name it, not by this machine's path
  assert "'runs/hopper/default-aaaa' has no checkpoint 2" in why and str(tmp_path) not in why
  # the unfinished run is the job's own: shown (not trained) where the report lists the runs
  assert os.path.basename(locate(shown, s.out, s.config, s.seeds).path) == \
      "default+representation-bbbb"


def test_a_cut_pretrained_run_whose_baseline_has_no_checkpoint_is_reported_partial(tmp_path):
  """A device's cut pre-trained run, collected without checkpoints (results/, 2026-12-24:
  Walker2D's, cut at 16 of 20 periods): the report lists it partial, with its folder, its
  curves and why it cannot resume; no job trains it."""
  base = _folder(tmp_path, "default-aaaa", 3)
  part = _folder(tmp_path, "default+representation-bbbb", 2, _record(f"{base}:0@2"),
                 returns=lambda c, seed, i: 10.0 * i + seed)
  s = _settings(tmp_path)
  entries = _plan([SECTIONS["representation"]], ["hopper"], s)
  resolve_entries(entries, [SECTIONS["representation"]], s)   # the baseline: seeds tie, seed 0
  pre = next(e for e in entries if e.cond.name == "pre-trained")
  assert pre.job is None and "has no checkpoint 2" in pre.note
  curves, status = collect("representation", entries, s)
  row = next(r for r in status if r["condition"] == "pre-trained")
  assert row["folder"] == os.path.relpath(part, s.out) and row["evaluations"] == 2
  assert row["status"].startswith("partial (2 of 3 evaluations); it cannot resume here: the "
                                  "baseline's policies cannot be read")
  mine = curves[curves.condition == "pre-trained"]
  assert sorted(mine.test_return) == [0.0, 1.0, 10.0, 11.0] and not mine.finished.any()



def test_two_folders_of_one_name_are_told_apart_by_their_checkpoints(tmp_path):
  a = _folder(tmp_path / "a", "default-aaaa", 3)
  b = _folder(tmp_path / "b", "default-aaaa", 3)
  c = _folder(tmp_path / "c", "default-aaaa", 3)         # copied without checkpoints
  _checkpoint(a, 2, '{"files": {"agent/x": "11"}}')
  _checkpoint(b, 2, '{"files": {"agent/x": "22"}}')      # another training, another actor
  assert not same_actor(f"{a}:1@2", f"{b}:1@2")
  assert identity_diff(_record(f"{a}:1@2"), _record(f"{b}:1@2")) == ["representation"]
  assert same_actor(f"{a}:1@2", f"{c}:1@2") and same_actor(f"{c}:1@2", f"{b}:1@2")
  shutil.copytree(os.path.join(a, "checkpoints"), os.path.join(c, "checkpoints"))
  assert same_actor(f"{a}:1@2", f"{c}:1@2")              # a copy: the same files
  assert not same_actor(f"{a}:1@2", f"{a}:0@2") and not same_actor(f"{a}:1@2", None)


def test_relocate_takes_the_folder_that_has_the_checkpoint(tmp_path):
  then = _folder(tmp_path / "then", "default-aaaa", 3)           # cleaned: no checkpoints
  now = _folder(tmp_path / "now", "default-aaaa", 3)
  _checkpoint(now, 2, "{}")
  run = os.path.join(os.path.dirname(now), "default+representation-bbbb")
  assert relocate(f"{then}:1@2", run) == f"{now}:1@2"
  other = os.path.join(os.path.dirname(then), "default+representation-bbbb")
  assert relocate(f"{now}:1@2", other) == f"{now}:1@2"     # the recorded one has it
  assert relocate("/a/runs/hopper/default-aaaa:1", run) == "/a/runs/hopper/default-aaaa:1"


def test_the_pre_trained_job_pins_the_baseline_s_last_checkpoint(tmp_path):
  config = dataclasses.replace(TINY, total_steps=600)       # 600 / 200: checkpoint 3 is last
  base = _folder(tmp_path, "default-aaaa", 4, {**_record(None), "td3": config.to_dict()})
  s = Settings(config, SEEDS, str(tmp_path), log=None)
  entries = _plan([SECTIONS["representation"]], ["hopper"], s)
  ref = next(e for e in entries if e.cond.name == "baseline")
  assert locate(ref.job, s.out, config, SEEDS).path == base
  _checkpoint(base, 3, "{}")
  resolve_entries(entries, [SECTIONS["representation"]], s)
  pre = next(e for e in entries if e.cond.name == "pre-trained")
  assert pre.note == "" and pre.job.representation == f"{base}:0@3"   # seeds tie: the first


def test_an_unfinished_run_under_an_older_folder_name_is_resumed(tmp_path, monkeypatch):
  base = _folder(tmp_path, "default-aaaa", 3)
  job, _, _ = _baseline_actor(_settings(tmp_path), "hopper", _info(base), dict(PRE.options),
                              PRE)
  assert job is None                       # no checkpoint yet: give it one
  _checkpoint(base, 2, "{}")
  job, _, _ = _baseline_actor(_settings(tmp_path), "hopper", _info(base), dict(PRE.options),
                              PRE)
  old = _folder(tmp_path, "default+representation-0123abcd", 2, job.record(TINY, SEEDS))
  seen = []
  monkeypatch.setattr(study_train, "train_run", lambda robot, config, seeds, path, **kw:
                      seen.append(path) or types.SimpleNamespace(finished=True))
  assert study_train.train_jobs([job], _settings(tmp_path)) == {old: "finished"}
  assert seen == [old] and folder_name([job], TINY, SEEDS) != os.path.basename(old)


def test_an_older_stage_cache_keeps_its_seed_and_loses_the_absolute_path(tmp_path):
  base = _folder(tmp_path, "default-aaaa", 3)
  _checkpoint(base, 2, "{}")
  os.makedirs(tmp_path / "representation")
  stage = tmp_path / "representation" / "stages.json"
  # as the eleventh session's code wrote it; seed 1 although the seeds tie (best_seed gives 0)
  stage.write_text(json.dumps({"hopper": {"folder": "default-aaaa", "seed": 1,
                                          "representation": f"/elsewhere/{base}:1"}}))
  s = _settings(tmp_path)
  entries = _plan([SECTIONS["representation"]], ["hopper"], s)
  resolve_entries(entries, [SECTIONS["representation"]], s)
  pre = next(e for e in entries if e.cond.name == "pre-trained")
  assert pre.job.representation == f"{base}:1@2"
  # taken for the folder's present training (no run_info.json here: "")
  assert json.loads(stage.read_text()) == {"hopper": {"folder": "default-aaaa", "seed": 1,
                                                      "trained": ""}}


def _trained(run_dir, started):
  with open(os.path.join(run_dir, "run_info.json"), "w") as f:
    json.dump([{"started_utc": started}], f)


def test_a_baseline_trained_again_under_the_same_name_is_read_again(tmp_path):
  """The stage cache names the training it read (run_info's start): a folder removed and
  trained again, or a baseline trained anew from a seeded copy of results/, is read again (its
  best seed here 0, where the cache said 1), not taken from the cache of the earlier one."""
  base = _folder(tmp_path, "default-aaaa", 3,
                 returns=lambda c, seed, i: 2.0 if seed == 0 else 1.0)
  _checkpoint(base, 2, "{}")
  _trained(base, "2026-12-22T12:00:00+00:00")
  os.makedirs(tmp_path / "representation")
  stage = tmp_path / "representation" / "stages.json"
  old = {"folder": "default-aaaa", "seed": 1, "trained": "2026-12-21T18:00:00+00:00"}
  stage.write_text(json.dumps({"hopper": old}))
  s = _settings(tmp_path)

  def pre_trained():
    entries = _plan([SECTIONS["representation"]], ["hopper"], s)
    resolve_entries(entries, [SECTIONS["representation"]], s)
    return next(e for e in entries if e.cond.name == "pre-trained").job.representation
  assert pre_trained() == f"{base}:0@2"
  assert json.loads(stage.read_text()) == {"hopper": {     # the record replaced kept
      "folder": "default-aaaa", "seed": 0, "trained": "2026-12-22T12:00:00+00:00",
      "earlier": [old]}}
  # the same training: the cache stands (seed 1 kept though seed 0 is better)
  stage.write_text(json.dumps({"hopper": {**old, "trained": "2026-12-22T12:00:00+00:00"}}))
  assert pre_trained() == f"{base}:1@2"


def _pre_trained_note(out) -> str:
  s = _settings(out)
  entries = _plan([SECTIONS["representation"]], ["hopper"], s)
  resolve_entries(entries, [SECTIONS["representation"]], s)
  pre = next(e for e in entries if e.cond.name == "pre-trained")
  assert pre.job is None
  return pre.note


def test_a_baseline_that_diverged_in_its_last_segment_is_named_as_the_reason(tmp_path):
  # seed 0's last evaluation is NaN; run.runner wrote no checkpoint after that segment
  base = _folder(tmp_path, "default-aaaa", 3,
                 returns=lambda c, seed, i: "nan" if (seed, i) == (0, 2) else 1.0)
  _checkpoint(base, 1, "{}")
  note = _pre_trained_note(tmp_path)
  assert note.startswith("the baseline diverged (default: seed(s) 0)")
  assert "checkpoint (2)" in note and base in note


def test_a_diverged_run_of_another_condition_is_named_as_that_condition_s(tmp_path):
  # the baseline's folder also holds the termination section's infinite bootstrap: its seed 1
  # diverged, which stopped the program, so the baseline has no last checkpoint either
  other = "infinite_bootstrap=1.0"
  base = _folder(tmp_path, "default-aaaa", 3, conditions=("default", other),
                 returns=lambda c, seed, i: "nan" if (c, seed, i) == (other, 1, 2) else 1.0)
  note = _pre_trained_note(tmp_path)
  assert note.startswith("another condition of the baseline's program diverged "
                         f"({other}: seed(s) 1)")
  assert "default:" not in note and base in note


def test_the_trained_controller_is_never_a_diverged_seed(tmp_path):
  # seed 0 ahead (5.0 before it diverged at the last evaluation), seed 1 at 1.0: seed 1
  _folder(tmp_path / "one", "default-aaaa", 3,
          returns=lambda c, seed, i: ("nan" if i == 2 else 5.0) if seed == 0 else 1.0)
  _folder(tmp_path / "all", "default-aaaa", 3,
          returns=lambda c, seed, i: "nan" if i == 2 else 1.0)
  for out, want in ((tmp_path / "one", 1), (tmp_path / "all", None)):
    s = _settings(out)
    ref = next(e for e in _plan([SECTIONS["representation"]], ["hopper"], s)
               if e.cond.name == "baseline")
    if want is not None:
      assert best_seed(ref.job, locate(ref.job, s.out, TINY, SEEDS)) == want
      continue
    with pytest.raises(ValueError, match="every seed of default diverged"):
      best_seed(ref.job, locate(ref.job, s.out, TINY, SEEDS))
    assert "every seed of default diverged" in _pre_trained_note(out)


def _baseline_job():
  ref = next(c for c in SECTIONS["representation"].conditions("hopper", 400)
             if c.name == "baseline")
  return make_job("hopper", ref, TINY)


def test_of_two_finished_copies_of_a_job_the_first_trained_is_reported(tmp_path):
  """A baseline trained again (a stage's source with checkpoints, beside the committed one)
  does not move what the sections report: locate takes the copy trained first, whatever the
  folders' names; without records, the first by name."""
  late = _folder(tmp_path, "default-aaaa", 3)
  early = _folder(tmp_path, "default-zzzz", 3, conditions=("default", "infinite_bootstrap=1.0"))
  job = _baseline_job()
  assert locate(job, str(tmp_path), TINY, SEEDS).path == late       # no records: by name
  _trained(late, "2026-12-22T15:00:00+00:00")
  _trained(early, "2026-12-21T18:00:00+00:00")
  assert locate(job, str(tmp_path), TINY, SEEDS).path == early
  shutil.rmtree(early)
  assert locate(job, str(tmp_path), TINY, SEEDS).path == late


def test_the_stage_source_stays_the_cached_copy_of_the_baseline(tmp_path):
  """Where results/ holds the baseline without checkpoints and a copy trained later as the
  stage's source (stages.json names it), the stage-2 jobs pin the source's actor while the
  reported baseline stays the first; the source trained again under its name is read again (the
  seeds tie: seed 0); a cached folder that no longer holds the finished baseline gives way to
  the reported one, whose policies cannot be read here."""
  first = _folder(tmp_path, "default-zzzz", 3)
  source = _folder(tmp_path, "default-aaaa", 3)
  _trained(first, "2026-12-21T18:00:00+00:00")
  _trained(source, "2026-12-22T15:00:00+00:00")
  _checkpoint(source, 2, "{}")
  os.makedirs(tmp_path / "representation")
  stage = tmp_path / "representation" / "stages.json"
  cached = {"folder": "default-aaaa", "seed": 1, "trained": "2026-12-22T15:00:00+00:00"}
  stage.write_text(json.dumps({"hopper": cached}))
  s = _settings(tmp_path)
  assert locate(_baseline_job(), s.out, TINY, SEEDS).path == first

  def pre_trained():
    entries = _plan([SECTIONS["representation"]], ["hopper"], s)
    resolve_entries(entries, [SECTIONS["representation"]], s)
    pre = next(e for e in entries if e.cond.name == "pre-trained")
    assert pre.note == ""
    return pre.job.representation
  assert pre_trained() == f"{source}:1@2"
  assert json.loads(stage.read_text()) == {"hopper": cached}
  stage.write_text(json.dumps({"hopper": {**cached, "trained": "2026-12-20T00:00:00+00:00"}}))
  assert pre_trained() == f"{source}:0@2"
  assert json.loads(stage.read_text()) == {"hopper": {
      **cached, "seed": 0, "earlier": [{**cached, "trained": "2026-12-20T00:00:00+00:00"}]}}
  shutil.rmtree(source)
  _folder(tmp_path, "default-aaaa", 2)                     # cut off: not finished
  note = _pre_trained_note(tmp_path)
  assert "cannot be read" in note and "default-zzzz" in note

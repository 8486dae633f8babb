"""A stage-2 condition finished from an earlier copy of its baseline stays reported: a device
call that trains the baseline again (results/ keeps no checkpoints, so a pre-trained run needs
a fresh baseline) writes a new stage record, and on 2026-12-24 that dropped Hopper's finished
phase run (period 0.6105 s from one baseline copy) from the representation section, whose new
record gave another period (1.1157 s). The record replaced is kept under "earlier" and a
condition finished under it, and not under the present one, is that condition's run."""
from __future__ import annotations

import dataclasses
import json
import os

from envdesign_jax.study import SECTIONS
from envdesign_jax.study.jobs import folder_name, make_job
from envdesign_jax.study.plan import describe
from envdesign_jax.study.resolve import _keep_earlier, resolve_entries
from envdesign_jax.study.runner import _plan, run_sections
from tests.helpers.study_folders import SEEDS, TINY
from tests.helpers.study_folders import checkpoint as _checkpoint
from tests.helpers.study_folders import run_folder as _folder
from tests.helpers.study_folders import settings as _settings

REP = SECTIONS["representation"]
CONDS = {c.name: c for c in REP.conditions("hopper", 400)}


def _period(t):
  return {"seed": 0, "steps": 1000, "dt": 0.0165, "per_joint": [t, 2 * t, t], "period": t}


def _trained(run_dir, started):
  with open(os.path.join(run_dir, "run_info.json"), "w") as f:
    json.dump([{"started_utc": started}], f)


def _stages(out, record):
  os.makedirs(os.path.join(out, "representation"), exist_ok=True)
  with open(os.path.join(out, "representation", "stages.json"), "w") as f:
    json.dump({"hopper": record}, f)


def _finished_run(out, cond, **options):
  """A finished run folder of ``cond`` with ``options`` in place of its stage placeholders."""
  job = make_job("hopper", dataclasses.replace(cond, options={**cond.options, **options}), TINY)
  labels = [",".join(f"{k}={v}" for k, v in job.traced) or "default"]
  return _folder(out, folder_name([job], TINY, SEEDS), 3, job.record(TINY, SEEDS),
                 conditions=labels)


def _resolved(out):
  entries = _plan([REP], ["hopper"], _settings(out))
  resolve_entries(entries, [REP], _settings(out))
  return {e.cond.name: e for e in entries}


def test_a_replaced_record_is_kept_newest_first_and_once():
  a = {"folder": "default-aaaa", "seed": 1, "trained": "t1"}
  b = {"folder": "default-bbbb", "seed": 0, "trained": "t2"}
  c = {"folder": "default-cccc", "seed": 2, "trained": "t3"}
  assert _keep_earlier(a, {}) == a                       # nothing before: no "earlier"
  assert _keep_earlier(b, a) == {**b, "earlier": [a]}
  assert _keep_earlier(c, {**b, "earlier": [a]}) == {**c, "earlier": [b, a]}
  # the folder trained again under its name is another record; the record itself is not kept
  again = {**a, "trained": "t4"}
  assert _keep_earlier(again, {**b, "earlier": [a]}) == {**again, "earlier": [b, a]}
  assert _keep_earlier(b, {**b, "earlier": [a, b]}) == {**b, "earlier": [a]}
  # one record of a training and seed, the one that has the period
  p = {**a, "period": _period(0.61)}
  assert _keep_earlier(c, {**a, "earlier": [p, b]}) == {**c, "earlier": [p, b]}


def test_a_phase_run_of_an_earlier_period_is_the_condition_s_until_the_present_one_is(tmp_path):
  _folder(tmp_path, "default-aaaa", 3)               # the present baseline (no run_info: "")
  old = {"folder": "default-bbbb", "seed": 1, "trained": "2026-12-23T22:04:41+00:00",
         "period": _period(0.61)}
  _stages(tmp_path, {"folder": "default-aaaa", "seed": 0, "trained": "",
                     "period": _period(1.12), "earlier": [old]})
  phase = CONDS["phase"]
  assert dict(_resolved(tmp_path)["phase"].job.traced)["phase_period"] == 1.12   # none finished
  assert _resolved(tmp_path)["phase"].source is None
  # the earlier copy's folder is gone (a phase run needs only the period it was given)
  _finished_run(tmp_path, phase, phase_period=0.61)
  e = _resolved(tmp_path)["phase"]
  assert dict(e.job.traced)["phase_period"] == 0.61 and e.source == old and e.note == ""
  _finished_run(tmp_path, phase, phase_period=1.12)
  e = _resolved(tmp_path)["phase"]
  assert dict(e.job.traced)["phase_period"] == 1.12 and e.source is None


def test_a_pre_trained_run_on_an_earlier_copy_needs_that_copy_s_training(tmp_path):
  _folder(tmp_path, "default-aaaa", 3)               # present: no checkpoint, cannot be read
  earlier = _folder(tmp_path, "default-bbbb", 3)
  _trained(earlier, "2026-12-23T22:04:41+00:00")
  old = {"folder": "default-bbbb", "seed": 1, "trained": "2026-12-23T22:04:41+00:00"}
  _stages(tmp_path, {"folder": "default-aaaa", "seed": 0, "trained": "", "earlier": [old]})
  pre = CONDS["pre-trained"]
  assert "has no checkpoint 2" in _resolved(tmp_path)["pre-trained"].note
  job = make_job("hopper", dataclasses.replace(pre, representation=f"{earlier}:1@2"), TINY)
  _folder(tmp_path, folder_name([job], TINY, SEEDS), 3, job.record(TINY, SEEDS))
  e = _resolved(tmp_path)["pre-trained"]
  assert e.job.representation == f"{earlier}:1@2" and e.source == old and e.note == ""
  # that folder trained again under its name holds another actor: its old record does not
  # serve; the present record's reason stands
  _trained(earlier, "2026-12-24T06:06:56+00:00")
  e = _resolved(tmp_path)["pre-trained"]
  assert e.job is None and "has no checkpoint 2" in e.note and e.source is None
  # the present record's own finished run comes first
  _trained(earlier, "2026-12-23T22:04:41+00:00")
  _checkpoint(os.path.join(tmp_path, "runs", "hopper", "default-aaaa"), 2, "{}")
  assert _resolved(tmp_path)["pre-trained"].source == old            # present one not run
  here = make_job("hopper", dataclasses.replace(
      pre, representation=f"{tmp_path}/runs/hopper/default-aaaa:0@2"), TINY)
  _folder(tmp_path, folder_name([here], TINY, SEEDS), 3, here.record(TINY, SEEDS))
  e = _resolved(tmp_path)["pre-trained"]
  assert e.source is None and e.job.representation.endswith("default-aaaa:0@2")


def test_the_readme_names_the_copy_a_condition_was_trained_from(tmp_path):
  _folder(tmp_path, "default-aaaa", 3)
  old = {"folder": "default-bbbb", "seed": 1, "trained": "x", "period": _period(0.61)}
  _stages(tmp_path, {"folder": "default-aaaa", "seed": 0, "trained": "",
                     "period": _period(1.12), "earlier": [old]})
  _finished_run(tmp_path, CONDS["phase"], phase_period=0.61)
  run_sections([REP], ["hopper"], _settings(tmp_path), "cmd", train=False)
  readme = (tmp_path / "representation" / "README.md").read_text()
  assert ("- hopper: baseline controller = seed 0 of `default-aaaa` (highest final test "
          "return); gait period T = 1.1200 s") in readme
  assert ("  - phase: trained from an earlier copy of the baseline, seed 1 of `default-bbbb`; "
          "gait period T = 0.6100 s (median over joints of [0.61, 1.22, 0.61]") in readme
  row = next(ln for ln in readme.splitlines() if ln.startswith("| hopper | phase | finished"))
  assert "phase=True" in row
  # stages.json is not rewritten with what the report adds
  with open(tmp_path / "representation" / "stages.json") as f:
    assert "kept" not in json.load(f)["hopper"]


def test_the_readme_gives_the_return_of_a_stage_source_other_than_the_reported_baseline(
        tmp_path):
  """A baseline trained again as the stages' source (a device call: results/ keeps no
  checkpoints) is not the table's baseline row (jobs.locate: the copy trained first); the
  README's Stages give that copy's own final test return beside it (2026-12-24: HalfCheetah's
  copy ended at 536.5, the reported baseline at 102.1)."""
  _folder(tmp_path, "default-aaaa", 3)                    # trained first: test return 1.0
  copy = _folder(tmp_path, "default-cccc", 3, returns=lambda c, seed, i: 5.0 + seed + i)
  _trained(copy, "2026-12-24T12:39:42+00:00")
  _stages(tmp_path, {"folder": "default-cccc", "seed": 1, "trained": "2026-12-24T12:39:42+00:00",
                     "period": _period(0.8)})
  run_sections([REP], ["hopper"], _settings(tmp_path), "cmd", train=False)
  readme = (tmp_path / "representation" / "README.md").read_text()
  # the copy's seeds end at the mean of their last 3 evaluations: 6.0 and 7.0
  assert ("- hopper: baseline controller = seed 1 of `default-cccc` (highest final test "
          "return); gait period T = 0.8000 s (median over joints of [0.8, 1.6, 0.8], a "
          "1000-step episode); this copy of the baseline ends at 6.5 (final test return, mean "
          "of 2 seed(s)); the table's baseline row is `runs/hopper/default-aaaa`, trained "
          "first") in readme
  assert "| hopper | baseline | finished | runs/hopper/default-aaaa |" in readme
  assert "| hopper | baseline | 2 | 1.0 [1.0, 1.0] |" in readme
  # where the source is the reported baseline, nothing is added
  _stages(tmp_path, {"folder": "default-aaaa", "seed": 0, "trained": "",
                     "period": _period(0.8)})
  run_sections([REP], ["hopper"], _settings(tmp_path), "cmd", train=False)
  readme = (tmp_path / "representation" / "README.md").read_text()
  assert "seed 0 of `default-aaaa`" in readme and "this copy of the baseline" not in readme


def test_a_stage_source_with_a_diverged_seed_gives_no_return_and_the_report_stands(tmp_path):
  """The copy's return is the table's summary of it (report.table), which a non-finite seed
  leaves out; until the review of 2026-12-24 such a copy stopped the whole report (stats'
  per-seed scores refuse NaN)."""
  _folder(tmp_path, "default-aaaa", 3)
  copy = _folder(tmp_path, "default-cccc", 3,
                 returns=lambda c, seed, i: float("nan") if seed == 1 else 5.0)
  _trained(copy, "2026-12-24T12:39:42+00:00")
  _stages(tmp_path, {"folder": "default-cccc", "seed": 0, "trained": "2026-12-24T12:39:42+00:00",
                     "period": _period(0.8)})
  run_sections([REP], ["hopper"], _settings(tmp_path), "cmd", train=False)
  readme = (tmp_path / "representation" / "README.md").read_text()
  assert "seed 0 of `default-cccc`" in readme and "this copy of the baseline" not in readme
  assert "| hopper | baseline | 2 | 1.0 [1.0, 1.0] |" in readme


def test_the_plan_lists_a_stage_2_run_finished_under_a_cached_record_as_finished(tmp_path):
  _folder(tmp_path, "default-aaaa", 3)
  old = {"folder": "default-bbbb", "seed": 1, "trained": "x", "period": _period(0.61)}
  _stages(tmp_path, {"folder": "default-aaaa", "seed": 0, "trained": "",
                     "period": _period(1.12), "earlier": [old]})
  s = _settings(tmp_path)

  def plan():
    text = describe([REP], ["hopper"], s)
    return next(ln for ln in text.splitlines() if ln.startswith("hopper:")), text
  head, text = plan()
  assert head.endswith("1 program(s) to train, 2 more after the baseline, 1 condition(s) "
                       "finished")                    # the baseline; no contacts to train
  phase = _finished_run(tmp_path, CONDS["phase"], phase_period=0.61)   # the earlier period
  head, text = plan()
  assert head.endswith("1 more after the baseline, 2 condition(s) finished")
  assert f"  finished in {os.path.basename(phase)}: [representation:phase]" in text
  # a present record that no longer names the baseline's training counts as an earlier one
  # (its period's phase run is finished), as the call would keep it; nothing is written
  _stages(tmp_path, {"folder": "default-aaaa", "seed": 0, "trained": "gone",
                     "period": _period(0.61)})
  before = (tmp_path / "representation" / "stages.json").read_text()
  head, _ = plan()
  assert head.endswith("1 more after the baseline, 2 condition(s) finished")
  assert (tmp_path / "representation" / "stages.json").read_text() == before
  # and the call agrees: the baseline cannot be read again here (no checkpoints for its
  # period), so it keeps the cached record's finished run
  e = _resolved(tmp_path)["phase"]
  assert dict(e.job.traced)["phase_period"] == 0.61 and e.note == ""
  assert "cannot be read" in _resolved(tmp_path)["pre-trained"].note
  # a present record without the period (the call would roll the baseline out for it): the
  # earlier record's finished phase run counts still; without that run, the phase waits
  _stages(tmp_path, {"folder": "default-aaaa", "seed": 0, "trained": "", "earlier": [old]})
  assert plan()[0].endswith("1 more after the baseline, 2 condition(s) finished")
  e = _resolved(tmp_path)["phase"]
  assert dict(e.job.traced)["phase_period"] == 0.61 and e.source == old
  _stages(tmp_path, {"folder": "default-aaaa", "seed": 0, "trained": ""})
  assert plan()[0].endswith("2 more after the baseline, 1 condition(s) finished")


def test_the_plan_finds_a_pre_trained_run_before_any_stage_record(tmp_path):
  """No stages.json yet (a results tree copied before its first report): the call picks the
  baseline's seed from its curves alone (seed 1 here) and finds the pre-trained run on it
  finished; --plan does the same, writing nothing."""
  base = _folder(tmp_path, "default-aaaa", 3, returns=lambda c, seed, i: 2.0 if seed else 1.0)
  job = make_job("hopper", dataclasses.replace(CONDS["pre-trained"],
                                               representation=f"{base}:1@2"), TINY)
  _folder(tmp_path, folder_name([job], TINY, SEEDS), 3, job.record(TINY, SEEDS))
  head = next(ln for ln in describe([REP], ["hopper"], _settings(tmp_path)).splitlines()
              if ln.startswith("hopper:"))
  assert head.endswith("1 more after the baseline, 2 condition(s) finished")  # waits: phase
  assert not os.path.exists(tmp_path / "representation")
  assert _resolved(tmp_path)["pre-trained"].job == job

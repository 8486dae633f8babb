"""Resolving the study's stage-2 conditions: the trained baseline a stage reads (its best seed,
the gait period of its episode: cached in <section>/stages.json) and the jobs the stages make,
a pre-trained representation pinned to the baseline's last checkpoint; and which of those
programs can compile before the second pass begins (early_actor_stages)."""
from __future__ import annotations

import dataclasses
import json
import os
import re

from envdesign_jax.run.files import write_json
from envdesign_jax.run.representation import check_pinned
from envdesign_jax.run.summary import diverged_seeds
from envdesign_jax.study import stages
from envdesign_jax.study.jobs import (
  Job,
  group_jobs,
  job_curves,
  locate,
  make_job,
  read_folder,
  stage_source,
  trained_id,
)
from envdesign_jax.study.sections import BASELINE, PERIOD, Condition, Section, wanted
from envdesign_jax.study.train import Settings, unfinished


def stage_file(s: Settings, section: str) -> str:
  return os.path.join(s.out, section, "stages.json")


def read_json(path: str) -> dict:
  if not os.path.isfile(path):
    return {}
  with open(path) as f:
    return json.load(f)


def _reference(entries, sec: Section, robot: str):
  """The entry of ``sec``'s reference condition (its baseline) on ``robot``."""
  return next(e for e in entries if e.section == sec.name and e.robot == robot
              and e.cond.name == sec.reference)


def _baseline_info(sec: Section, robot: str, entries, s: Settings, need_period: bool) -> dict:
  """{"folder", "seed", "period"...} of the section's trained baseline on ``robot`` (cached in
  <section>/stages.json) with its "job" and "run" folder (not cached), or {"waiting": why}
  while the baseline is not finished. The run is jobs.stage_source's: the cached folder while
  it holds the baseline finished (a copy trained again for its checkpoints, beside the one
  the sections report), else the located one."""
  ref = _reference(entries, sec, robot)
  cache = read_json(stage_file(s, sec.name))
  info = cache.get(robot, {})
  folder = stage_source(ref.job, s.out, s.config, s.seeds, info)
  if folder is None or not folder.finished:
    return {"waiting": f"its stage needs the finished {sec.reference!r} run first"}
  # an older cache also kept the baseline's absolute "RUN_DIR:SEED" (now pinned in _baseline_actor)
  changed = info.pop("representation", None) is not None
  # which training of the folder the entry was read from: a folder trained again under the same
  # name (removed and retrained, or a baseline trained anew from a seeded copy) is read again;
  # an entry written before it named one is taken for the folder's present training
  trained = trained_id(folder.path)
  if info and "trained" not in info and info.get("folder") == os.path.basename(folder.path):
    info["trained"], changed = trained, True
  if info.get("folder") != os.path.basename(folder.path) or (need_period and
                                                             "period" not in info) \
          or info.get("trained") != trained:
    stages.check_baseline_first(ref.job, folder)
    try:
      info = {"folder": os.path.basename(folder.path), "seed": stages.best_seed(ref.job, folder),
              "trained": trained}
    except ValueError as e:         # every seed diverged
      return {"waiting": _rel(e, s)}
    if need_period:
      try:
        info["period"] = stages.gait_period(ref.job, folder, info["seed"])
      except ValueError as e:       # e.g. a folder unpacked without its checkpoints
        return {"waiting": f"the baseline's policies cannot be read ({_rel(e, s)})"}
    cache[robot], changed = _keep_earlier(info, cache.get(robot, {})), True
  if changed:
    os.makedirs(os.path.dirname(stage_file(s, sec.name)), exist_ok=True)
    write_json(stage_file(s, sec.name), cache)
  return {**info, "job": ref.job, "run": folder}


def _keep_earlier(info: dict, old: dict) -> dict:
  """``info`` (a new stage record of a robot) with the record it replaces, and those that one
  kept, under "earlier" (newest first, once each): a stage-2 condition finished from an earlier
  copy of the baseline (its period, its actor) stays that condition's run (_from_earlier)."""
  past = [{k: v for k, v in old.items() if k != "earlier"}] if old.get("folder") else []
  kept: dict = {}                 # (folder, training, seed) -> its record, one with a period
  for rec in past + list(old.get("earlier", [])):
    same = (rec.get("folder"), rec.get("trained"), rec.get("seed"))
    if same != (info["folder"], info["trained"], info["seed"]) and (
            same not in kept or ("period" in rec and "period" not in kept[same])):
      kept[same] = rec
  return {**info, "earlier": list(kept.values())} if kept else info


def _stage_options(e, period) -> dict:
  return {k: (float(period) if v == PERIOD else v) for k, v in e.cond.options.items()}


def _from_earlier(e, info: dict, s: Settings):
  """(job, record) of ``e`` made from the first of the baseline's earlier stage records
  (_keep_earlier) under which it is finished here, or None. A pre-trained condition's record
  needs its baseline folder here, finished and of the recorded training (trained_id), for the
  actor's path; a phase condition's needs only the recorded period (or, where none was found,
  --phase-period-fallback, as the present record's would)."""
  for rec in info.get("earlier", []):
    if "folder" not in rec or "seed" not in rec:
      continue
    period = (rec.get("period") or {}).get("period") or s.phase_period_fallback
    if PERIOD in e.cond.options.values() and not period:
      continue
    cond = dataclasses.replace(e.cond, options=_stage_options(e, period))
    if e.cond.representation == BASELINE:
      run = read_folder(os.path.join(s.out, "runs", e.robot, rec["folder"]))
      if run is None or not run.finished or not run.holds(info["job"], s.config, s.seeds) \
              or "trained" not in rec or trained_id(run.path) != rec["trained"]:
        continue
      cond = dataclasses.replace(cond, representation=f"{os.path.abspath(run.path)}:"
                                                      f"{rec['seed']}@{run.n_total - 1}")
    job = make_job(e.robot, cond, s.config)
    done = locate(job, s.out, s.config, s.seeds)
    if done is not None and done.finished:
      return job, rec
  return None


def resolve_entries(entries, sections, s: Settings):
  """Jobs for the stage-2 conditions whose baseline is trained (placeholders filled in): made
  from the baseline's present stage record, or from an earlier one (e.source) where the
  condition finished under that one and not under the present one."""
  by_name = {sec.name: sec for sec in sections}
  for e in entries:
    if e.job is not None:
      continue
    sec = by_name[e.section]
    need_period = PERIOD in e.cond.options.values()
    info = _baseline_info(sec, e.robot, entries, s, need_period)
    if "waiting" in info:
      # the baseline not read again (no checkpoints for its period, every seed diverged): a
      # run finished under the cached records stands, as --plan finds it (_peek)
      found = _peek(e, _reference(entries, sec, e.robot).job,
                    read_json(stage_file(s, sec.name)).get(e.robot, {}), s)
      if found is None:
        e.note = info["waiting"]
      else:
        (e.job, e.source), e.note = found, ""
      continue
    _resolve_present(e, info, s, need_period)
    done = e.job is not None and locate(e.job, s.out, s.config, s.seeds)
    if not (done and done.finished):
      earlier = _from_earlier(e, info, s)
      if earlier is not None:
        (e.job, e.source), e.note, e.shown = earlier, "", None


def peek_finished(entries, sections, s: Settings) -> list:
  """``entries`` with each stage-2 entry that is finished under its baseline's cached stage
  record (<section>/stages.json: the present one, else an earlier one) replaced by a copy that
  holds its job, for --plan (study.plan): nothing is rolled out, restored from a checkpoint
  or written. A present record that no longer names the finished baseline's folder and training
  is taken for an earlier one, as the call would keep it (_keep_earlier) once it has read the
  baseline again; one that lacks a period the condition needs is passed over."""
  by_name = {sec.name: sec for sec in sections}
  out = []
  for e in entries:
    job = None
    if e.job is None:
      sec = by_name[e.section]
      found = _peek(e, _reference(entries, sec, e.robot).job,
                    read_json(stage_file(s, sec.name)).get(e.robot, {}), s)
      job = found[0] if found else None
    out.append(e if job is None else dataclasses.replace(e, job=job))
  return out


def _peek(e, ref_job: Job, info: dict, s: Settings):
  """(job, the earlier record it came from or None) of ``e`` where it is finished under the
  cached stage records ``info`` (peek_finished), else None; restores no checkpoint, writes
  nothing."""
  folder = stage_source(ref_job, s.out, s.config, s.seeds, info)
  if folder is None or not folder.finished:
    return None
  need_period = PERIOD in e.cond.options.values()
  past = list(info.get("earlier", []))
  info = {**info, "job": ref_job, "run": folder}
  name, trained = os.path.basename(folder.path), trained_id(folder.path)
  present = info.get("folder") == name and info.get("trained") == trained
  if "folder" in info and not present:
    # stale: the call reads the baseline again and keeps this record as an earlier one
    past.insert(0, {k: v for k, v in info.items() if k not in ("earlier", "job", "run")})
  if not present and not need_period:
    try:        # the record the call will write, where it needs no period: from the curves
      stages.check_baseline_first(ref_job, folder)
      info = {**info, "folder": name, "seed": stages.best_seed(ref_job, folder),
              "trained": trained}
      present = True
    except ValueError:              # every seed diverged (the call waits), or not condition 0
      pass
  if present and (not need_period or "period" in info):
    c = dataclasses.replace(e)
    _resolve_present(c, info, s, need_period)
    done = c.job is not None and locate(c.job, s.out, s.config, s.seeds)
    if done and done.finished:
      return c.job, None
  return _from_earlier(e, {**info, "earlier": past}, s)


def _resolve_present(e, info: dict, s: Settings, need_period: bool):
  opts = dict(e.cond.options)
  if need_period:
    period = info["period"]["period"] or s.phase_period_fallback
    if period is None:
      e.note = (f"no gait period found in the baseline's episode "
                f"({info['period']['reason']}); --phase-period-fallback gives one")
      return
    opts = _stage_options(e, period)
  if e.cond.representation == BASELINE:
    e.job, e.note, e.shown = _baseline_actor(s, e.robot, info, opts, e.cond)
  else:
    e.job = make_job(e.robot, dataclasses.replace(e.cond, options=opts), s.config)


def _baseline_actor(s: Settings, robot: str, info: dict, opts: dict,
                    cond: Condition) -> tuple[Job | None, str, Job | None]:
  """(job, "", None) of a condition on the baseline actor ``info`` names, pinned to the finished
  baseline's last checkpoint (its step follows from the run's config, so a results tree copied
  without checkpoints still finds its finished runs: jobs compare the actor by folder name,
  seed and step); (None, why, the job if a partial run of it is here) when that run is still
  to train and the checkpoint is missing."""
  run = info["run"]
  final_step = run.n_total - 1        # the checkpoint a finished run saves last (run.runner)
  rep = f"{os.path.abspath(run.path)}:{info['seed']}@{final_step}"
  job = make_job(robot, dataclasses.replace(cond, options=opts, representation=rep), s.config)
  done = locate(job, s.out, s.config, s.seeds)
  if done is None or not done.finished:
    try:
      check_pinned(rep)
    except ValueError as e:       # e.g. a folder unpacked without its checkpoints
      shown = job if done is not None else None
      # run.runner writes no checkpoint after a segment where any run of the program diverged
      own = diverged_seeds(job_curves(info["job"], run))
      bad = own or diverged_seeds(run.curves)
      if bad:
        who = "the baseline" if own else "another condition of the baseline's program"
        runs = "; ".join(f"{c}: seed(s) {' '.join(map(str, v))}" for c, v in bad.items())
        return None, (f"{who} diverged ({runs}) in its last segment, so the baseline's last "
                      f"checkpoint ({final_step}) was never written: retrain it "
                      f"(remove {run.path})"), shown
      return None, f"the baseline's policies cannot be read ({_rel(e, s)})", shown
  return job, "", None


def _rel(e, s: Settings) -> str:
  """``e``'s text (an exception or a str) with the run folders' paths relative to the study's
  folder (runs/...), as the status tables name them, not this machine's: ``s.out`` replaced
  where a path starts with it (not inside another path)."""
  text = str(e)
  roots = {os.path.abspath(s.out), os.path.normpath(s.out), s.out.rstrip(os.sep)}
  for root in sorted(roots, key=len, reverse=True):
    text = re.sub(r"(?<![\w./-])" + re.escape(root + os.sep), "", text)
  return text


def early_actor_stages(entries, sections, s: Settings, only=None) -> list[list[Job]]:
  """The stage-2 programs on a trained actor (pre-trained) whose baseline has finished by now
  and that no finished folder holds, grouped as they will train, so that run.ahead can compile
  them while the first pass's last program trains (study.train.train_jobs asks when that one
  begins). Until 2026-12-24 the second pass's first such program compiled in front of its
  training: Walker2D's pre-trained program 158 s on an H100, its baseline finished two
  programs before. Resolved on copies of ``entries`` (the call resolves its own after the
  first pass), though the baselines' entries in <section>/stages.json are written now, as the
  second pass would write them; the phase conditions are left out (stage2_ahead's, and their
  period needs rollouts of the baseline)."""
  copies = [dataclasses.replace(e) for e in entries
            if e.job is not None or (e.cond.representation == BASELINE
                                     and wanted(only, e.robot, e.cond.name))]
  resolve_entries(copies, sections, s)
  made = [c.job for c in copies if c.job is not None and c.cond.representation == BASELINE]
  return group_jobs(unfinished(made, s))

"""Running sections: every selected section's first-stage conditions trained together (a run
asked for by several sections once, one program per static group), then the stages that need a
trained baseline (the phase period, the pre-trained representation), then the ISD
generalisation test, then each section's curves, figure, table and README, and STUDY.md."""
from __future__ import annotations

import dataclasses
import os

import pandas as pd

from envdesign_jax.run import condition_label
from envdesign_jax.run.ahead import Ahead
from envdesign_jax.study import report, stages
from envdesign_jax.study.jobs import job_curves, locate, make_job, read_folder, trained_id
from envdesign_jax.study.resolve import early_actor_stages, read_json, resolve_entries, stage_file
from envdesign_jax.study.sections import (
  ALL_ROBOTS,
  PERIOD,
  Condition,
  Section,
  robots_for,
  wanted,
)
from envdesign_jax.study.train import ProgramsFailed, Settings, stage2_ahead, train_jobs


@dataclasses.dataclass
class Entry:
  """One condition of a section on a robot: its job once known, and why not otherwise."""

  section: str
  robot: str
  cond: Condition
  job: object = None
  note: str = ""
  shown: object = None    # a job that cannot train here (note says why), its partial runs shown
  source: dict | None = None   # the earlier stage record a finished stage-2 job was made from


def _plan(sections, robots, s: Settings) -> list[Entry]:
  entries = []
  for sec in sections:
    for robot in robots_for(sec, robots):
      for c in sec.conditions(robot, s.config.total_steps):
        job = make_job(robot, c, s.config) if c.stage == 1 else None
        entries.append(Entry(sec.name, robot, c, job))
  return entries


def _report_entries(sections, robots, entries, s: Settings) -> list[Entry]:
  """What the outputs cover, section by section in each section's robot order: the planned
  ``entries`` and the entries of every other robot that has a run of it under ``s.out``
  already (the section's own robots, then any other with a run of a condition besides the
  reference, as Hopper's survival bonus): a call for some robots rewrites a section's outputs
  over every robot it has results for, not over those robots alone."""
  planned: dict[tuple, list[Entry]] = {}
  for e in entries:
    planned.setdefault((e.section, e.robot), []).append(e)
  out = []
  for sec in sections:
    named = robots_for(sec, robots)
    for robot in dict.fromkeys([*sec.robots, *named, *ALL_ROBOTS]):
      if robot in named:
        out += planned.get((sec.name, robot), [])
        continue
      if robot not in sec.robots and not os.path.isdir(os.path.join(s.out, "runs", robot)):
        continue
      mine = _plan([sec], [robot], s)
      ref = next((e.job for e in mine if e.cond.name == sec.reference), None)
      # beyond the section's own robots, a run of its reference (the shared baseline) is not one
      if any(e.job is not None and (robot in sec.robots or e.job != ref)
             and locate(e.job, s.out, s.config, s.seeds) is not None for e in mine):
        out += mine
  return out


def check_conditions(sections, robots, budget: int, names) -> tuple[str, ...] | None:
  """``names`` (condition names to train, or None for all; "_" may stand for a space, as in
  no_contacts; ROBOT:NAME names a condition on that robot only, so that one device call's
  PLAN items can each train their own: hopper:pre-trained,halfcheetah:phase) checked against
  the conditions of ``sections`` on ``robots``, as their names (sections.wanted reads them): a
  clear error naming any that none of them has."""
  if names is None:
    return None
  have: dict[str, list[str]] = {}
  for sec in sections:
    for r in robots_for(sec, robots):
      mine = have.setdefault(r, [])
      mine += [c.name for c in sec.conditions(r, budget) if c.name not in mine]
  every = list(dict.fromkeys(n for mine in have.values() for n in mine))

  def spelled(n, among):
    return n if n in among else {m.replace(" ", "_"): m for m in among}.get(n)

  out, bad = [], []
  for n in names:
    robot, colon, name = n.rpartition(":")
    if not colon and spelled(n, every):
      out.append(spelled(n, every))
    elif not colon:
      bad.append(n)
    elif robot not in have:
      raise ValueError(f"condition {n!r}: robot {robot!r} is not in this call; its robots: "
                       f"{list(have)}")
    elif spelled(name, have[robot]) is None:
      raise ValueError(f"unknown condition {name!r} of {robot} (in {n!r}); its conditions "
                       f"here: {have[robot]}")
    else:
      out.append(f"{robot}:{spelled(name, have[robot])}")
  if bad or not out:
    raise ValueError(f"unknown condition(s) {bad or list(names)} for these sections and "
                     f"robots; conditions: {every}")
  return tuple(out)


# the draw of the cross-test rows cached before they named theirs: one key for every seed
EARLIER_DRAW = f"key {stages.KEY_SEED} for every seed"


def _cached_rows(old: pd.DataFrame, robot: str, folder: str, conditions, want: int,
                 draw: str = stages.DRAW, trained: str = ""):
  """The cached generalisation rows of ``conditions`` of ``robot`` tested from run folder
  ``folder`` (a basename: it hashes the config, budget and seeds) with test starts of ``draw``,
  or None unless all ``want`` are there (a cache written before the folder column, or by
  another budget, is redone). ``trained``: the folder's training (jobs.trained_id); rows of an
  earlier training under the same name are redone, rows cached before they named theirs are
  taken as this one's."""
  if not len(old) or "folder" not in old.columns:
    return None
  have = old[(old.robot == robot) & (old.folder == folder) & old.condition.isin(conditions)
             & (old.draw == draw)]
  if "trained" in have.columns:
    have = have[have.trained.fillna(trained).astype(str) == trained]
  return have if len(have) == want else None


def _testable(folder) -> bool:
  """Whether a finished folder still has checkpoints to test its policies from."""
  d = os.path.join(folder.path, "checkpoints")
  return os.path.isdir(d) and bool(os.listdir(d))


def _merge_rows(old: pd.DataFrame, new: pd.DataFrame, robots) -> pd.DataFrame:
  """``new`` (this call's rows) with the rows of ``old`` of robots this call did not handle (the
  GPU launcher ran one process per robot into the same --out until 2026-12-22)."""
  keep = old[~old.robot.isin(list(robots))] if len(old) and "robot" in old.columns else old
  return pd.concat([keep, new], ignore_index=True) if len(keep) else new


def _generalisation(sec: Section, entries, s: Settings) -> tuple[pd.DataFrame | None, list]:
  """Every finished policy of a condition that sets the cross-test's factor, tested on every such
  value of the section (one program per folder); cached in <section>/generalisation.csv (rows
  keyed by robot, run folder, condition and the draw of test starts) and redone only when rows
  are missing. Returns this call's robots' rows (the file keeps those of the other robots too)
  and lines for the README: each robot's draw of test starts, and every finished folder that
  could not be tested."""
  factor = sec.generalisation.factor
  path = os.path.join(s.out, sec.name, "generalisation.csv")
  old = pd.read_csv(path) if os.path.isfile(path) else pd.DataFrame()
  if len(old):
    old["draw"] = old["draw"].fillna(EARLIER_DRAW) if "draw" in old.columns else EARLIER_DRAW
  frames, notes = [], []
  robots = list(dict.fromkeys(e.robot for e in entries if e.section == sec.name))
  for robot in robots:
    mine = [e for e in entries if e.section == sec.name and e.robot == robot and e.job
            and factor in e.cond.options]
    values = [float(e.cond.options[factor]) for e in mine]
    done = {}
    for e in mine:
      f = locate(e.job, s.out, s.config, s.seeds)
      if f is not None and f.finished:
        done.setdefault(f.path, (f, [], trained_id(f.path)))[1].append(e)

    def cached(f, es, trained, draw):
      return _cached_rows(old, robot, os.path.basename(f.path), [e.cond.name for e in es],
                          len(es) * len(values) * len(s.seeds), draw, trained)
    # one draw per robot, so that its table's comparisons stay paired: when a folder tested
    # with the earlier draw can no longer be tested again (copied without its checkpoints),
    # every folder of the robot keeps its earlier rows; a folder with no earlier rows is then
    # tested with today's draw, and the note names it (its comparisons are not paired)
    stuck = [f for f, es, t in done.values() if cached(f, es, t, stages.DRAW) is None
             and cached(f, es, t, EARLIER_DRAW) is not None and not _testable(f)]
    tested, unpaired = False, []
    for f, es, trained in done.values():
      folder = os.path.basename(f.path)
      have = cached(f, es, trained, EARLIER_DRAW) if stuck else None
      if have is None:
        have = cached(f, es, trained, stages.DRAW)
        if have is not None and stuck:
          unpaired.append(os.path.relpath(f.path, s.out))
      if have is not None:
        frames.append(have)
        tested = True
        continue
      try:
        df = stages.cross_test(f, [e.job for e in es], factor, values, s.config.eval_episodes)
      except ValueError as e:         # e.g. a folder unpacked without its checkpoints
        s.log and s.log(f"[study] generalisation of {f.path} skipped: {e}")
        notes.append(f"{robot} {', '.join(x.cond.name for x in es)} "
                     f"({os.path.relpath(f.path, s.out)}): not tested, "
                     + str(e).replace(f.path, "the folder"))
        continue
      names = {condition_label(dict(e.job.traced)): e.cond.name for e in es}
      frames.append(df.assign(robot=robot, folder=folder, condition=df.condition.map(names),
                              train_value=df.condition.map(
                                  {condition_label(dict(e.job.traced)):
                                   float(e.cond.options[factor]) for e in es}),
                              draw=stages.DRAW, trained=trained))
      tested = True
      if stuck:
        unpaired.append(os.path.relpath(f.path, s.out))
    if stuck:
      where = ", ".join(os.path.relpath(f.path, s.out) for f in stuck)
      notes.append(f"{robot}: the test starts are the earlier draw ({EARLIER_DRAW}: the "
                   f"same {s.config.eval_episodes} initial states for every policy), kept "
                   f"because its policies cannot be tested again (no checkpoints in {where})"
                   + (f"; {', '.join(unpaired)} had no rows of that draw and "
                      f"{'is' if len(unpaired) == 1 else 'are'} tested from starts of "
                      f"{stages.DRAW}, so {'its' if len(unpaired) == 1 else 'their'} "
                      "comparisons with the rest are not paired" if unpaired else ""))
    elif tested:
      notes.append(f"{robot}: each seed's policies are tested from "
                   f"{s.config.eval_episodes} initial states of their own ({stages.DRAW}), "
                   "the same for every condition and test value")
  if not frames:
    return None, notes
  out = pd.concat(frames, ignore_index=True)
  os.makedirs(os.path.dirname(path), exist_ok=True)
  _merge_rows(old, out, robots).to_csv(path, index=False)
  return out, notes


def collect(sec_name: str, entries, s: Settings) -> tuple[pd.DataFrame, list[dict]]:
  """(tidy curves of every run of the section, one status row per condition)."""
  frames, status = [], []
  for e in (e for e in entries if e.section == sec_name):
    row = {"robot": e.robot, "condition": e.cond.name, "folder": "", "evaluations": 0}
    job = e.job if e.job is not None else e.shown
    f = locate(job, s.out, s.config, s.seeds) if job is not None else None
    if f is None:
      row["status"] = e.note or "not started"
    else:
      rows = job_curves(job, f)
      cut = f"partial ({f.n_evals} of {f.n_total} evaluations)"
      row.update(folder=os.path.relpath(f.path, s.out), evaluations=f.n_evals,
                 total=f.n_total, status="finished" if f.finished else
                 (f"{cut}; it cannot resume here: {e.note}" if e.note else cut))
      if len(rows):
        keep = [c for c in report.CURVE_COLUMNS if c in rows.columns]
        frames.append(rows[keep].assign(section=sec_name, robot=e.robot,
                                        condition=e.cond.name, finished=f.finished,
                                        run_folder=row["folder"]))
    status.append(row)
  curves = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
  return curves, status


def _stage_copies(sec: Section, entries, status: list[dict], info: dict, s: Settings):
  """Adds to each robot's stage record in ``info`` (for the README's Stages, not stages.json)
  whose baseline copy, the stages' source, is not the folder the section's baseline row
  reports (jobs.locate: the one trained first) that copy's final test return, the mean over
  its seeds ("copy_final", "copy_seeds"), and the row's folder ("reported"): the stage-2
  conditions are compared with the reported baseline, not with the copy they came from."""
  for robot, rec in info.items():
    row = next((r for r in status if r["robot"] == robot
                and r["condition"] == sec.reference), None)
    src = os.path.join("runs", robot, str(rec.get("folder", "")))
    if row is None or not rec.get("folder") or row["folder"] in ("", src):
      continue
    ref = next(e for e in entries if e.section == sec.name and e.robot == robot
               and e.cond.name == sec.reference)
    copy = read_folder(os.path.join(s.out, src))
    if copy is None or not copy.finished:
      continue
    # the table's own summary (report.table: a copy with a diverged seed gives none)
    t = report.table(job_curves(ref.job, copy).assign(robot=robot, condition=sec.reference,
                                                      finished=True))
    if len(t):
      rec.update(copy_final=float(t["final"].iloc[0]), copy_seeds=int(t["n_seeds"].iloc[0]),
                 reported=row["folder"])


def _early(entries, sections, s: Settings, only):
  """train_jobs' ``then``: what the first pass's last program compiles beside it, the phase
  stand-ins of every baseline that is to train (stage2_ahead, taken now: once a baseline has
  trained earlier in the pass it would leave its phase program out) and the pre-trained
  programs of the baselines finished by the time that program begins."""
  phase = stage2_ahead(entries, sections, s, only)
  return lambda: phase + early_actor_stages(entries, sections, s, only)


def run_sections(sections: list[Section], robots, s: Settings, command: str,
                 train: bool = True, only=None) -> dict:
  """Trains what is missing of ``sections`` (on ``robots``, default each section's own; of the
  conditions named in ``only`` if given), then writes every section's outputs, over all their
  conditions and over ``robots`` and every other robot with a run of the section under
  ``s.out``, and STUDY.md. Returns {section: (curves, status)}."""
  only = check_conditions(sections, robots, s.config.total_steps, only)
  entries = _plan(sections, robots, s)

  def jobs():
    return [e.job for e in entries if e.job is not None and wanted(only, e.robot, e.cond.name)]
  taken, again, trained = {}, {}, set()
  ahead = Ahead() if train and s.ahead() else None     # one for both passes: see stage2_ahead
  try:
    if train:
      taken = train_jobs(jobs(), s, trained=trained, ahead=ahead,
                         then=_early(entries, sections, s, only))
    everyone = _report_entries(sections, robots, entries, s)
    resolve_entries(everyone, sections, s)
    if train:   # only the jobs the stages have just made possible: no group the first pass
      # took up (stopped at the deadline, diverged, ...) is taken up again past --max-minutes
      again = train_jobs(jobs(), s, skip=taken, trained=trained, ahead=ahead)
  finally:
    if ahead is not None:
      ahead.close()
  out = {}
  for sec in sections:
    gen, notes = _generalisation(sec, everyone, s) if sec.generalisation else (None, [])
    curves, status = collect(sec.name, everyone, s)
    info = read_json(stage_file(s, sec.name))
    for e in everyone:          # which earlier stage record a finished stage-2 run came from
      if e.section == sec.name and e.source is not None and e.robot in info:
        rec = {**e.source, "condition": e.cond.name}
        if PERIOD not in e.cond.options.values():
          rec.pop("period", None)           # a period is named only where the condition used one
        info[e.robot].setdefault("kept", []).append(rec)
    _stage_copies(sec, everyone, status, info, s)
    # the command is recorded as one that trained the section only where it trained one of the
    # section's programs (a rerun that finds them finished, or has no time to start, did not)
    mine = any(e.job in trained for e in everyone if e.section == sec.name)
    report.write_section(sec, curves, status, s, command, stage_info=info, generalisation=gen,
                         trained=mine, gen_notes=notes)
    out[sec.name] = (curves, status)
  report.write_study(s.out)
  failed = {p: v for p, v in {**taken, **again}.items() if v.startswith("failed")}
  if failed:
    raise ProgramsFailed("; ".join(f"{os.path.relpath(p, s.out)}: {v}" for p, v in failed.items()))
  return out

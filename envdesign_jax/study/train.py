"""Training the study's jobs: what is missing, one program per static group (train_run on the
group's folder), the groups one after the other within one deadline for the whole call."""
from __future__ import annotations

import dataclasses
import json
import os
import time
import traceback

import jax

from envdesign_jax.run import train_run
from envdesign_jax.run.ahead import Ahead
from envdesign_jax.run.folder import norm
from envdesign_jax.run.runner import TrainingDiverged
from envdesign_jax.study.jobs import (
    Job,
    folder_name,
    group_jobs,
    locate,
    read_folder,
    standin_job,
)
from envdesign_jax.study.sections import BASELINE, wanted
from envdesign_jax.td3 import TD3Config

MIN_MINUTES = 1.0      # a group is not started with less time than this left


class ProgramsFailed(RuntimeError):
  """Programs of a study call that raised (not diverged): run_sections trains the others and
  writes every section first, then raises this, naming them."""


@dataclasses.dataclass
class Settings:
  """How the study trains: the TD3 config (total_steps = the budget), the seeds, the output
  folder, segment length, checkpoints with or without the replay buffer, the deadline, the
  phase period to use where the baseline's gait gives none (a policy that falls at once)."""

  config: TD3Config
  seeds: tuple[int, ...]
  out: str
  segment_evals: int = 10
  checkpoint_buffer: bool = True
  deadline: float | None = None        # time.time() by which every call stops
  phase_period_fallback: float | None = None   # T (s) where no gait period can be estimated
  log: object = print
  # compile the next program while one trains (run.ahead); None: on a GPU/TPU, not on a CPU
  # (whose cores the running program uses)
  compile_ahead: bool | None = None

  def ahead(self) -> bool:
    if self.compile_ahead is None:
      return jax.default_backend() != "cpu"
    return bool(self.compile_ahead)

  def minutes_left(self) -> float | None:
    return None if self.deadline is None else (self.deadline - time.time()) / 60.0


def _folder_for(group: list[Job], s: Settings) -> str:
  """Where ``group`` trains: the unfinished folder that holds exactly its conditions where
  there is one (its name may be older than folder_name's: a resume is not thrown away), else
  its folder_name under <out>/runs/<robot>."""
  located = [locate(j, s.out, s.config, s.seeds) for j in group]
  if all(f is not None for f in located) and len({f.path for f in located}) == 1:
    if norm(located[0].record["conditions"]) == norm([dict(j.traced) for j in group]):
      return located[0].path
  return os.path.join(s.out, "runs", group[0].robot, folder_name(group, s.config, s.seeds))


def _run_args(group: list[Job], s: Settings) -> dict:
  """train_run's (and compile_ahead's) arguments for ``group``'s program."""
  j0 = group[0]
  return dict(env=j0.robot, config=j0.config(s.config), seeds=list(s.seeds),
              env_kwargs=dict(j0.static_env) or None,
              conditions=[dict(j.traced) for j in group], representation=j0.representation)


def _program(group: list[Job]) -> str:
  """The name a group's program is compiled ahead under: its static config and its number of
  conditions (what shapes it; the traced values do not), so that a stand-in's compile
  (stage2_ahead) serves the group that its baseline's results make."""
  return repr((group[0].group_key, len(group)))


def baseline_jobs(entries, sections) -> dict[tuple[str, str], Job]:
  """{(section, robot): the job of the section's reference condition (its baseline)}."""
  ref = {sec.name: sec.reference for sec in sections}
  return {(e.section, e.robot): e.job for e in entries if e.cond.name == ref[e.section]}


def stage2_ahead(entries, sections, s: Settings, only=None) -> list[list[Job]]:
  """The stage-2 programs that can compile before their baseline is trained, grouped as they
  will train: those reading no actor of it (the phase condition: its period is a traced factor,
  so a stand-in period gives the same program) whose baseline this call trains (in ``only``, if
  given) and has not finished. ``entries``: study.runner's (section, robot, cond, job: None
  for stage 2)."""
  def named(e):
    return wanted(only, e.robot, e.cond.name)
  base = baseline_jobs(entries, sections)
  called = {e.job for e in entries if e.job is not None and named(e)}
  out = []
  for e in entries:
    b = base.get((e.section, e.robot))
    if e.job is not None or e.cond.representation == BASELINE or not named(e) or b not in called:
      continue
    f = locate(b, s.out, s.config, s.seeds)
    if f is None or not f.finished:
      out.append(standin_job(e.robot, e.cond, s.config))
  return group_jobs(out)


class _Begin:
  """train_run's progress_fn that starts ``groups``' compiles ahead at its first call (the
  step-0 evaluation of a fresh run, so once the run's own programs are compiled; a resumed run's
  first segment), not before: two compiles at once each take about twice as long on a GPU's
  host (2026-12-23, H100: Hopper's first program 261 s beside the phase program's compile,
  119 s alone the day before; experiments/gpu/README.md), so the first program would train that
  much later while the other still compiles beside its training. Called again, it does nothing."""

  def __init__(self, ahead: Ahead | None, groups, s: Settings):
    self._todo = [(_program(g), _run_args(g, s)) for g in groups] if ahead is not None else []
    self._ahead = ahead

  def __call__(self, *_):
    todo, self._todo = self._todo, []
    for name, kwargs in todo:
      self._ahead.start(name, **kwargs)


def _then(then, log) -> list[list[Job]]:
  """train_jobs' ``then`` groups (asked now if a function). Only compile time hangs on them:
  an error while finding them is logged, and nothing compiles early, rather than stopping
  the program about to train."""
  if not callable(then):
    return list(then)
  try:
    return list(then())
  except Exception:  # noqa: BLE001 - e.g. an unreadable stages.json; the second pass says it
    log(f"[study] nothing compiled beside the last program:\n{traceback.format_exc()}")
    return []


def unfinished(jobs, s: Settings) -> list[Job]:
  """``jobs``, each once and in order, but those a finished folder under ``s.out`` holds."""
  return [j for j in dict.fromkeys(jobs)
          if not ((f := locate(j, s.out, s.config, s.seeds)) and f.finished)]


def _note_compile_ahead(path: str, took: float | None, since: float) -> None:
  """Adds ``compile_ahead_s`` to the timing.json that train_run has written since ``since`` (its
  ``compile_s`` is 0 then: the program was compiled already): a compile beside a training run
  took 1.9-2.0x one on an idle host (H100: Hopper 221 s against 119 s, Walker2D 245 s
  against 121 s, experiments/gpu/README.md), and study.estimate lays such compiles out by
  these."""
  f = os.path.join(path, "timing.json")
  if (took is None or not took > 0 or jax.process_index() != 0 or not os.path.isfile(f)
      or os.path.getmtime(f) < since):     # a call that trained nothing keeps the last's
    return
  try:
    with open(f) as fh:
      timing = json.load(fh)
    if timing.get("compile_s"):
      return
    timing["compile_ahead_s"] = took
    with open(f, "w") as fh:
      json.dump(timing, fh, indent=2)
  except (OSError, ValueError, AttributeError):
    pass


def train_jobs(jobs: list[Job], s: Settings, skip=(), trained: set | None = None,
               ahead: Ahead | None = None, then=()) -> dict:
  """Trains the jobs no finished folder holds, one program per group; returns
  {folder path: "finished" | "stopped" | "not started" | "diverged: ..."} for the groups
  this call took up. Groups whose folder is in ``skip`` (every group an earlier pass of the
  same call took up, whatever its status) are left alone. ``trained``, if given, gets the
  jobs of every group that trained (any status but "not started"). On a GPU each next program
  compiles while one trains (``ahead``: an Ahead shared by the calls of one study call, else
  one of this call's own), and the groups ``then`` (stage2_ahead; or a function that gives
  them, asked when the last one begins: resolve.early_actor_stages) while the last one
  trains, each from the moment the one training has compiled its own (_Begin)."""
  log = s.log or (lambda *_: None)
  todo = unfinished(jobs, s)
  status = {}
  groups = group_jobs(todo)
  paths = [_folder_for(g, s) for g in groups]
  own = ahead is None and s.ahead() and (len(groups) > 1 or bool(then))
  ahead = Ahead() if own else (ahead if s.ahead() else None)
  try:
    for i, group in enumerate(groups):
      j0, path = group[0], paths[i]
      if path in skip:
        continue
      left = s.minutes_left()
      if left is not None and left < MIN_MINUTES:
        log(f"[study] {path}: not started ({left:.1f} min left of --max-minutes)")
        status[path] = "not started"
        continue
      log(f"[study] program {i + 1}/{len(groups)}: {j0.robot} {os.path.basename(path)} "
          f"({len(group)} condition(s) x {len(s.seeds)} seed(s))")
      nexts, took = [], None         # what compiles while this one trains; its own compile
      if ahead is not None:
        note, took = ahead.wait(_program(group)) or (None, None)
        if note:
          log(f"[study] program {i + 1}/{len(groups)}: {note}")
        nxt = next((k for k in range(i + 1, len(groups)) if paths[k] not in skip), None)
        # the last: the stage-2 programs that need no trained actor
        nexts = [groups[nxt]] if nxt is not None else _then(then, log)
      begin = _Begin(ahead, nexts, s)
      old = read_folder(path)
      # a checkpoint without the replay buffer cannot resume exactly: such a run starts over
      resume = old is None or old.record.get("checkpoint_buffer", True)
      try:
        a, since = _run_args(group, s), time.time()
        res = train_run(a.pop("env"), a.pop("config"), a.pop("seeds"), path, **a,
                        segment_evals=s.segment_evals, max_minutes=left, checkpoint=True,
                        checkpoint_buffer=s.checkpoint_buffer, resume=bool(resume), log=log,
                        progress_fn=begin)
        status[path] = "finished" if res.finished else "stopped"
        _note_compile_ahead(path, took, since)
      except TrainingDiverged as e:
        log(f"[study] {path}: {e}")
        status[path] = f"diverged: {e}"
      except Exception as e:  # noqa: BLE001 - the other programs still train (run_sections
        # raises it again once every section is written: ProgramsFailed)
        log(f"[study] {path}: failed:\n{traceback.format_exc()}")
        status[path] = f"failed: {type(e).__name__}: {e}"
      begin()                        # a run that failed before its first evaluation
      if trained is not None:
        trained.update(group)
  finally:
    if own:
      ahead.close()
  return status

"""``--plan``: what a study call would train, as programs, before it trains anything.

A study call's cost is counted in programs (one per static config: runner, jobs.group_jobs),
not in runs: on a GPU the training step is launch-bound, so a program of 5 runs takes about as
long as one of 15 (experiments/gpu/README.md). describe() lists, robot by robot, the programs
that are missing under ``--out`` (not started, or cut off and how far they got), the conditions
already finished there, and the stage-2 programs that wait on a trained baseline (the phase
condition's gait period, the pre-trained representation's actor): the same grouping that
training uses, with those placeholders standing in, so nothing is rolled out or read but the
run folders' config.json and curves.csv and the sections' stages.json (a stage-2 condition
finished under a cached stage record is listed finished: resolve.peek_finished). Each program
to train gets an estimate of its minutes on a GPU from the GPU runs under ``--out``
(study.estimate), to size a device call by; the last line sizes it (MAX_MIN, the
study.sh calls and the device budget they spend: estimate.device_call).
"""
from __future__ import annotations

import dataclasses
import os

from envdesign_jax.robots import asset_digest
from envdesign_jax.study.estimate import (
  CROSS_TEST_S,
  GpuTimings,
  Program,
  device_call,
  gpu_timings,
  kind_of,
)
from envdesign_jax.study.jobs import (
  Job,
  group_jobs,
  locate,
  other_physics,
  read_folder,
  stage_source,
  standin_job,
)
from envdesign_jax.study.resolve import peek_finished, read_json, stage_file
from envdesign_jax.study.runner import _plan, check_conditions
from envdesign_jax.study.sections import BASELINE, wanted
from envdesign_jax.study.train import (
  Settings,
  _folder_for,
  _program,
  baseline_jobs,
  stage2_ahead,
  unfinished,
)

# _baseline_state's words for a stage-2 program this call can train
TRAINS_FIRST, BASELINE_FINISHED = "its baseline trains first", "its baseline is finished"


def _steps(job: Job, s: Settings) -> str:
  """A program's training steps: agent steps, or env steps where the program holds each run's
  actions itself (max_repeat: the runs' repeats differ, td3.repeat)."""
  cfg = job.config(s.config)
  if cfg.max_repeat:
    return f"{cfg.total_steps} env steps (each run acting every AR of them)"
  return f"{cfg.total_steps // int(dict(job.static_env).get('action_repeat', 1))} agent steps"


def _baseline_state(everything, called, sections, section: str, s: Settings) -> str:
  """Whether this call can train a stage-2 program: its section's baseline finished with its
  checkpoints (networks are read from them), finished without (results/ keeps none), not
  finished yet (then it trains first, in this call), or left out by --conditions.
  ``everything``: the robot's entries before --conditions; ``called``: the jobs it keeps."""
  ref_name = next(sec.reference for sec in sections if sec.name == section)
  ref = next(e for e in everything if e.section == section and e.cond.name == ref_name)
  f = stage_source(ref.job, s.out, s.config, s.seeds,      # resolve._baseline_info's folder
                   read_json(stage_file(s, section)).get(ref.robot, {}))
  if (f is None or not f.finished) and ref.job not in called:
    return (f"its baseline ({ref_name!r}) is not finished and not in --conditions: it cannot "
            "train in this call")
  if f is None or not f.finished:
    return TRAINS_FIRST
  if not os.path.isdir(os.path.join(f.path, "checkpoints")):
    return (f"cannot train here: its baseline's folder {os.path.basename(f.path)} keeps no "
            "checkpoint (a folder copied without them, as results/ keeps its runs)")
  return BASELINE_FINISHED


def _todo_state(group, located, s: Settings) -> str:
  """Where ``group`` trains (train._folder_for, as train_jobs picks it) and how far that
  folder got; a cut-off run of its conditions elsewhere (grouped otherwise) is named too."""
  path = _folder_for(group, s)
  here = read_folder(path)
  if here is not None and here.n_evals:
    again = ("resumes" if here.record.get("checkpoint_buffer", True)
             else "starts over: its checkpoints hold no replay buffer")
    return (f"cut off at {here.n_evals} of {here.n_total} evaluations in "
            f"{os.path.basename(path)} (a rerun {again})")
  other = [f for f in (located[j] for j in group) if f is not None and f.path != path]
  if other:
    f = max(other, key=lambda f: f.n_evals)
    return (f"not started (a run cut off at {f.n_evals} of {f.n_total} evaluations in "
            f"{os.path.basename(f.path)} holds some of it, in another grouping: it trains "
            f"afresh in {os.path.basename(path)})")
  return "not started"


@dataclasses.dataclass
class _Estimates:
  """The GPU estimates of a plan's programs (study.estimate): their sum, the robots estimated
  (in order) and those with no GPU timing."""

  timings: GpuTimings
  minutes: float = 0.0
  robots: list = dataclasses.field(default_factory=list)
  untimed: set = dataclasses.field(default_factory=set)

  def of(self, group, s: Settings) -> str:
    """"; about M min on a GPU" for ``group``'s program (counted in the sum), or ""."""
    robot, cfg = group[0].robot, group[0].config(s.config)
    m = self.timings.minutes(robot, cfg.total_steps, bool(cfg.max_repeat),
                             kind_of(group[0].static_env, group[0].representation))
    if m is None:
      self.untimed.add(robot)
      return ""
    self.minutes += m
    if robot not in self.robots:
      self.robots.append(robot)
    return f"; about {m:.1f} min on a GPU"

  def line(self, out: str, called: float | None) -> str | None:
    """The plan's last line: the sum, the cards it comes from and the robots it leaves out;
    ``called``: the minutes as one call lays the compiles out (GpuTimings.as_called)."""
    missing = (f"; none for {', '.join(sorted(self.untimed))}: no GPU timing of it there"
               if self.untimed else "")
    if self.robots:
      cards = sorted(set().union(*(self.timings.devices[r] for r in self.robots)))
      lead = (f"about {called:.1f} min as one call trains them, in this order, each compile "
              f"but the first behind the training before it; at most {self.minutes:.1f} min"
              if called is not None else f"at most {self.minutes:.1f} min")
      return (f"GPU estimate: {lead} for the programs of {', '.join(self.robots)} (each "
              "its compile + env steps x its robot's median step, from the GPU runs under "
              f"{out} on {', '.join(cards)}; study/estimate.py)" + missing)
    if self.untimed:
      return (f"GPU estimate: none (no run folder of {', '.join(sorted(self.untimed))} under "
              f"{out} was trained on a GPU)")
    return None


def _names(group, name_of) -> str:
  return ", ".join(name_of[j] for j in group)


def _as_called(planned, entries, sections, s: Settings, only, waiting) -> list[list[Program]]:
  """The call's programs in the order it trains them (runner.run_sections): the first pass's
  groups over every robot, then the stage-2 groups that can train (``waiting``: those), the
  ``early`` ones marked (train.stage2_ahead, resolve.early_actor_stages)."""
  def program(group, early=False):
    cfg = group[0].config(s.config)
    return Program(group[0].robot, cfg.total_steps, bool(cfg.max_repeat), early,
                   kind_of(group[0].static_env, group[0].representation))
  todo = group_jobs(unfinished([e.job for e in entries if e.job is not None], s))
  early = {_program(g) for g in stage2_ahead(planned, sections, s, only)}
  # a stage on the baseline's actor compiles beside the first pass's last program when its
  # baseline is finished by then (resolve.early_actor_stages): trained by an earlier program
  # of the pass, or before the call
  base = baseline_jobs(planned, sections)
  last = set(todo[-1]) if todo else set()
  early |= {_program([standin_job(e.robot, e.cond, s.config)]) for e in entries
            if e.job is None and e.cond.representation == BASELINE
            and base.get((e.section, e.robot)) not in last}
  second = [g for g in group_jobs([standin_job(e.robot, e.cond, s.config)
                                   for e in entries if e.job is None]) if _program(g) in waiting]
  return [[program(g) for g in todo], [program(g, _program(g) in early) for g in second]]


def describe(sections, robots, s: Settings, only=None, timings_from: str | None = None) -> str:
  """The plan of ``run_sections(sections, robots, s, only=only)`` as text (module docstring);
  trains nothing, writes nothing. The GPU estimates come from the run folders under
  ``timings_from`` (default ``s.out``): a folder seeded without a robot's runs (seed_study.py)
  can be estimated from the folder it was seeded from."""
  only = check_conditions(sections, robots, s.config.total_steps, only)
  planned = peek_finished(_plan(sections, robots, s), sections, s)
  entries = [e for e in planned if wanted(only, e.robot, e.cond.name)]
  n_seeds = len(s.seeds)
  lines = [f"plan: {', '.join(sec.name for sec in sections)}; {n_seeds} seed(s) x "
           f"{s.config.total_steps} env steps per run; under {s.out}"]
  todo_programs = todo_runs = waiting_programs = 0
  trains: set[Job] = set()            # the first-stage jobs this call trains
  est = _Estimates(gpu_timings(timings_from or s.out))
  waiting = set()                     # stage-2 programs this call can train
  for robot in dict.fromkeys(e.robot for e in entries):
    mine = [e for e in entries if e.robot == robot]
    called = {e.job for e in mine if e.job is not None}
    first = {}                          # job -> its first entry (a shared job named once)
    for e in mine:
      first.setdefault(e.job if e.job is not None else standin_job(e.robot, e.cond, s.config), e)
    name_of = {j: f"{e.section}:{e.cond.name}" for j, e in first.items()}
    stage1 = [j for j, e in first.items() if e.job is not None]
    located = {j: locate(j, s.out, s.config, s.seeds) for j in stage1}
    done = [j for j in stage1 if located[j] is not None and located[j].finished]
    todo = group_jobs([j for j in stage1 if j not in done])
    trains.update(j for group in todo for j in group)
    later = group_jobs([j for j, e in first.items() if e.job is None])
    lines.append(f"{robot}: {len(todo)} program(s) to train, {len(later)} more after the "
                 f"baseline, {len(done)} condition(s) finished")
    for group in todo:
      state = _todo_state(group, located, s)
      lines.append(f"  train: {len(group)} condition(s) x {n_seeds} seed(s) = "
                   f"{len(group) * n_seeds} runs, {_steps(group[0], s)} "
                   f"[{_names(group, name_of)}]: {state}{est.of(group, s)}")
      todo_programs, todo_runs = todo_programs + 1, todo_runs + len(group) * n_seeds
    for group in later:
      state = _baseline_state([e for e in planned if e.robot == robot], called, sections,
                              first[group[0]].section, s)
      if state in (TRAINS_FIRST, BASELINE_FINISHED):
        waiting.add(_program(group))
      lines.append(f"  after the baseline: {len(group)} condition(s) x {n_seeds} seed(s), "
                   f"{_steps(group[0], s)} [{_names(group, name_of)}]: {state}"
                   + est.of(group, s))
      waiting_programs += 1
    by_folder: dict[str, list[Job]] = {}
    for j in done:
      by_folder.setdefault(os.path.basename(located[j].path), []).append(j)
    for folder, jobs in by_folder.items():
      lines.append(f"  finished in {folder}: [{_names(jobs, name_of)}]")
    if stale := other_physics(s.out, robot):
      lines.append(f"  not used, trained on another assets/{robot}.xml than today's (asset "
                   f"{asset_digest(robot)}; move them aside): " + ", ".join(
                       f"{os.path.basename(f.path)} ({f.record['asset']})" for f in stale))
  lines.append(f"in all: {todo_programs} program(s) to train ({todo_runs} runs), at most "
               f"{waiting_programs} more after their baseline (a stage-2 run is found "
               "finished here only under its section's stages.json; a cut-off one is not looked "
               "for: its job is known once the baseline's period or actor is read); each "
               "program costs about the same whatever its runs on a GPU "
               "(experiments/gpu/README.md)")
  called = est.timings.as_called(*_as_called(planned, entries, sections, s, only, waiting))
  if (last := est.line(timings_from or s.out, called)) is not None:
    lines.append(last)
  if called is not None and not est.untimed:
    # a cross-tested section of a robot that trains (its table is written after MAX_MIN; such
    # sections have no stage-2 conditions)
    crossed = {sec.name for sec in sections if sec.generalisation is not None}
    tested = {(e.robot, e.section) for e in entries if e.section in crossed and e.job in trains}
    c = device_call(called, CROSS_TEST_S * len(tested))
    after = f" and {len(tested)} cross-test(s) after MAX_MIN" if tested else ""
    lines.append(f"device call: MAX_MIN={c.max_min} (a minute over the estimate), {c.calls} "
                 f"study.sh call(s), about {c.budget_s} s of the session's device budget with a "
                 f"fresh machine's start{after} (experiments/gpu/README.md; a failed start "
                 "costs about 90 s more, a refusal 15 s)")
  return "\n".join(lines)

"""How long a study program will take on a GPU, from the GPU runs already under ``--out``.

``--plan`` uses it to size a device call (MAX_MIN of experiments/gpu/study.sh). The training
step is launch-bound on a GPU, so a program's cost is set by its robot's env step, not by how
many runs it holds (experiments/gpu/README.md); an estimate is therefore

    compile + env steps x (the robot's median microseconds per env step)

with the step the median over the timing.json of every run folder under ``<out>/runs`` that a
GPU trained: per env step = ``us_per_training_step`` / the env's action_repeat (1 for a held
program, which steps by env steps: td3.repeat), and the compile (init and step-0 evaluation
included) the largest one recorded for a program of the same robot and kind (held or not), else
of any robot's of that kind, as the compiles of older records left the init out (a robot's
compiles differ: Walker2D's static programs 43-115 s, Humanoid's 211 s, 2026-12-22). Each
program's estimate counts its compile, so their sum is an upper bound by up to one compile a
program (and by the part already trained for a run cut off that resumes: it is counted whole, as
a study call on a GPU keeps no replay buffer and starts such a run over).
``GpuTimings.as_called`` lays the compiles out as one call runs them (study.train, run.ahead):
only the call's first program and the second pass's first where nothing compiled it early (on
the actor of a baseline the first pass's last program trained, or a phase program whose baseline
finished before the call) compile in front of their training; every other compiles while
the one before it trains, and shows only where it takes longer than that training (a compile
beside a run counts as the largest such compile recorded for the robot and kind, timing.json's
compile_ahead_s, written since 2026-12-24; without one, as a compile in front). Two stage-2
kinds of program step slower (KINDS): on a pre-trained representation (the frozen actor's
layers run in every forward pass) 11-19 % over its robot's others on an H100 (2026-12-24: Ant
2577 us, Hopper 2203, Walker2D 2639), and with the phase inputs (fed to every layer) Hopper's
2186 us; so such a program's step is the median of its robot's programs of its kind, else its
robot's other median times the median ratio of the robots that have both, and the other
programs' median leaves those kinds out. Runs of the same robot differ by about 20 % in their
step (more runs, another card), so this is a guide for planning, not a measurement.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import statistics

from envdesign_jax.robots import other_asset


@dataclasses.dataclass(frozen=True)
class Program:
  """One program of a call, as GpuTimings.as_called counts it: its robot, env steps, whether it
  holds its runs' actions (td3.repeat), and ``early``: a stage-2 program that compiles while
  the first pass's last program trains (study.train.stage2_ahead: the phase condition, before
  its baseline is trained; resolve.early_actor_stages: on the actor of a baseline trained
  before that program)."""

  robot: str
  env_steps: int
  held: bool = False
  early: bool = False
  kind: str | None = None       # one of KINDS, or None


@dataclasses.dataclass
class GpuTimings:
  """Per robot the us per env step of each GPU program (``kind_us``: per kind of KINDS those
  of that kind, ``env_us``: the others); per (robot, held) the compiles."""

  env_us: dict[str, list[float]] = dataclasses.field(default_factory=dict)
  kind_us: dict[str, dict[str, list[float]]] = dataclasses.field(default_factory=dict)
  robot_compile_s: dict[tuple[str, bool], list[float]] = dataclasses.field(default_factory=dict)
  # the compiles made beside a training run (timing.json's compile_ahead_s, study.train)
  robot_ahead_s: dict[tuple[str, bool], list[float]] = dataclasses.field(default_factory=dict)
  devices: dict[str, set[str]] = dataclasses.field(default_factory=dict)    # per robot

  @property
  def compile_s(self) -> dict[bool, list[float]]:
    """Per kind the compiles of every robot."""
    out: dict[bool, list[float]] = {}
    for (_, held), v in self.robot_compile_s.items():
      out.setdefault(held, []).extend(v)
    return out

  def _compile(self, held: bool, robot: str | None = None, beside: bool = False) -> float:
    """The largest compile of ``robot``'s programs of this kind, else of any robot's (of this
    kind, else of the other); ``beside``: of a compile made beside a training run, the
    largest such of ``robot``'s of this kind if any was recorded, else as above."""
    if beside and self.robot_ahead_s.get((robot, held)):
      return max(self.robot_ahead_s[(robot, held)])
    every = self.compile_s
    return max(self.robot_compile_s.get((robot, held)) or every.get(held)
               or every.get(not held) or [0.0])

  def timed(self, robot: str) -> bool:
    return bool(self.env_us.get(robot)
                or any(mine.get(robot) for mine in self.kind_us.values()))

  def step_us(self, robot: str, kind: str | None = None) -> float:
    """``robot``'s us per env step of a program of ``kind`` (module docstring)."""
    med = statistics.median
    if kind is not None and self.kind_us.get(kind, {}).get(robot):
      return med(self.kind_us[kind][robot])
    if self.env_us.get(robot):
      mine = self.kind_us.get(kind, {}) if kind is not None else {}
      ratios = [med(v) / med(self.env_us[r]) for r, v in mine.items()
                if v and self.env_us.get(r)]
      return med(self.env_us[robot]) * (med(ratios) if ratios else 1.0)
    return med([x for v in self.kind_us.values() for x in v.get(robot, [])])

  def _train(self, robot: str, env_steps: int, kind: str | None = None) -> float:
    return env_steps * self.step_us(robot, kind) * 1e-6

  def minutes(self, robot: str, env_steps: int, held: bool,
              kind: str | None = None) -> float | None:
    """The estimate of one program (module docstring), or None without a GPU timing of
    ``robot``."""
    if not self.timed(robot):
      return None
    return (self._compile(held, robot) + self._train(robot, env_steps, kind)) / 60.0

  def as_called(self, first: list[Program], second: list[Program]) -> float | None:
    """Minutes for one study call to train ``first`` (its first pass) and then ``second``
    (the stage-2 programs), in that order, with the compiles laid out as study.train does on
    a GPU: the call's first program compiles before it trains; from then on one background
    thread (run.ahead) compiles, one program at a time, the next program while one trains, and
    the ``early`` stage-2 programs (study.train.stage2_ahead; resolve.early_actor_stages: on
    an actor whose baseline is finished by then) while the first pass's last trains; a
    program whose compile was not started ahead (the second pass's first, where it reads the
    actor of a baseline that program trained) compiles before it trains. None without a GPU
    timing of every robot."""
    order = [*first, *second]
    if not order or any(not self.timed(p.robot) for p in order):
      return None
    ready: dict[int, float] = {}          # program (index) -> when its compile is done
    free = clock = 0.0                    # when the background thread is free; the call's time

    def ahead(i: int, at: float):
      nonlocal free
      if i not in ready:
        ready[i] = free = max(at, free) + self._compile(order[i].held, order[i].robot, beside=True)
    for i, p in enumerate(order):
      start = max(clock, ready[i]) if i in ready else clock + self._compile(p.held, p.robot)
      if i + 1 < len(first):
        ahead(i + 1, start)
      elif i + 1 == len(first):           # the first pass's last: the early stage-2 programs
        for k, q in enumerate(second):
          if q.early:
            ahead(len(first) + k, start)
      elif i + 1 < len(order):
        ahead(i + 1, start)
      clock = start + self._train(p.robot, p.env_steps, p.kind)
    return clock / 60.0


KINDS = ("pre-trained", "phase")

# What a device call costs beyond its training (experiments/gpu/README.md, 2026-12-24): a
# machine's start counted about 80 s on an H100 (a 513 s call spent 594 s of the budget) and 180 s
# on an H200 (a 516 s call spent 695 s), the larger taken as a call may get either; each call
# about 20 s beyond its wait (the set-up, the archive, the gap to the next call); the first call
# of experiments/gpu/study.sh waits 500 s, each next one 540 s.
START_S, PER_CALL_S, FIRST_WAIT_S, WAIT_S = 180, 20, 500, 540
# the study process's sections written after its last program (figures, tables, STUDY.md: 35 s
# for two sections on an H200, 2026-12-24), beyond --max-minutes as the cross-tests are
REPORT_S = 40
# a section's cross-test (sections.Section.generalisation: isd, torque_limits) of one robot
# after the training, about a minute on a GPU (2026-12-21, H100)
CROSS_TEST_S = 60


@dataclasses.dataclass(frozen=True)
class DeviceCall:
  """The device call for ``minutes`` of training as estimated: its MAX_MIN (a minute over the
  estimate, rounded up), the study.sh calls that wait it out, and the device budget they
  spend with the machine's start."""

  max_min: int
  calls: int
  budget_s: int


def device_call(minutes: float, after_s: float = 0.0) -> DeviceCall:
  """The call to size for ``minutes`` (GpuTimings.as_called) on a fresh machine; ``after_s``:
  the seconds its sections spend after MAX_MIN (the cross-tests, CROSS_TEST_S a robot) beside
  the REPORT_S that writing them takes."""
  if not (minutes >= 0 and math.isfinite(minutes)):
    raise ValueError(f"minutes must be a finite number >= 0, got {minutes!r}")
  if not (after_s >= 0 and math.isfinite(after_s)):
    raise ValueError(f"after_s must be a finite number >= 0, got {after_s!r}")
  max_min = math.ceil(minutes) + 1
  wait = 60 * max_min + after_s + REPORT_S
  calls = 1 + math.ceil(max(0, wait - FIRST_WAIT_S) / WAIT_S)
  return DeviceCall(max_min, calls, math.ceil(START_S + wait + PER_CALL_S * calls))


def kind_of(static_env, representation) -> str | None:
  """The kind (KINDS) of a program of these static env options ({name: value} or its items)
  and representation, or None."""
  if representation is not None:
    return "pre-trained"
  return "phase" if dict(static_env).get("phase") else None


def _read(path: str) -> dict | None:
  try:
    with open(path) as f:
      out = json.load(f)
  except (OSError, ValueError):
    return None
  return out if isinstance(out, dict) else None


def _entry(timing: dict, record: dict):
  """(us per env step, compile s or 0, compile ahead s or 0, held, kind (KINDS) or None,
  device) of one GPU program's timing, or None for a CPU's, a call that trained nothing, or a
  record this cannot read."""
  device = timing.get("device")
  if not isinstance(device, str) or device.lower().startswith("cpu"):
    return None
  try:
    us, ran = float(timing["us_per_training_step"]), int(timing["periods_this_call"])
    held = bool((record.get("td3") or {}).get("max_repeat"))
    k = 1 if held else int(record.get("action_repeat") or 1)
    compile_s = float(timing.get("compile_s") or 0.0)
    ahead_s = float(timing.get("compile_ahead_s") or 0.0)
  except (KeyError, TypeError, ValueError, AttributeError):
    return None
  if not (ran > 0 and us > 0 and k > 0):
    return None
  kind = kind_of(record.get("env_kwargs") or {}, record.get("representation"))
  return us / k, compile_s, ahead_s, held, kind, device


def gpu_timings(out: str) -> GpuTimings:
  """The GPU timings of every run folder under ``<out>/runs`` (a CPU's are left out, and so are
  those of another asset than today's: robots.other_asset)."""
  t = GpuTimings()
  root = os.path.join(out, "runs")
  for robot in sorted(os.listdir(root)) if os.path.isdir(root) else []:
    if not os.path.isdir(os.path.join(root, robot)):
      continue
    for name in sorted(os.listdir(os.path.join(root, robot))):
      d = os.path.join(root, robot, name)
      timing, record = _read(os.path.join(d, "timing.json")), _read(os.path.join(d, "config.json"))
      got = _entry(timing, record) if timing and record and not other_asset(robot, record) \
          else None
      if got is None:
        continue
      us, compile_s, ahead_s, held, kind, device = got
      (t.env_us if kind is None else t.kind_us.setdefault(kind, {})).setdefault(
          robot, []).append(us)
      if compile_s > 0:
        t.robot_compile_s.setdefault((robot, held), []).append(compile_s)
      if ahead_s > 0:
        t.robot_ahead_s.setdefault((robot, held), []).append(ahead_s)
      t.devices.setdefault(robot, set()).add(device)
  return t

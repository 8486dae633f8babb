"""Curricula: a schedule over env steps for any traced factor, evaluated inside the jitted program.

    from envdesign_jax.curriculum import step_schedule, linear_schedule, apply
    cur = {"kappa": step_schedule(0.3, 0.0, at=180_000)}             # 0.3, then 0 from 180k
    cur = {"torque_scale": linear_schedule(1.6, 1.0, 0, 500_000)}    # large to small limits
    params_now = apply(params, cur, env_steps)                        # jittable, vmappable

A schedule's values are traced leaves (they may differ across a vmapped batch of conditions);
its kind (step or linear) names its text form only: both kinds evaluate by one formula (a step
is a linear schedule with t0 = t1).

A run-wide curriculum is static structure of the program (td3.make_train's ``curriculum``).
Per-condition curricula (``Scheduled``) are data instead: the train env params together with a
schedule per factor whose values have the condition axis, so conditions that schedule a factor
differently, or not at all (start = end = the condition's own value), train in one program.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from envdesign_jax.factors import EnvParams, check_values

KINDS = ("step", "linear")


@struct.dataclass
class Schedule:
  """value(t) = start before t0; end from t1; in between ``start`` (step) or the straight line
  from start at t0 to end at t1 (linear). t counts env steps."""

  start: jax.Array
  end: jax.Array
  t0: jax.Array
  t1: jax.Array
  kind: str = struct.field(pytree_node=False, default="linear")

  def __call__(self, t):
    # one formula for both kinds (so schedules of either kind stack into one batch): ``end``
    # from t1 on, ``start`` before t0, the straight line in between (empty for a step)
    t = jnp.asarray(t, jnp.float32)
    frac = jnp.clip((t - self.t0) / jnp.maximum(self.t1 - self.t0, 1e-9), 0.0, 1.0)
    return jnp.where(t >= self.t1, self.end, self.start + frac * (self.end - self.start))


def _f(x):
  return jnp.asarray(x, jnp.float32)


def step_schedule(start, end, at) -> Schedule:
  """``start`` for env steps < at, then ``end``."""
  if not float(at) >= 0 or not math.isfinite(float(at)):
    raise ValueError(f"step_schedule: at must be >= 0 env steps, got {at!r}")
  return Schedule(_f(start), _f(end), _f(at), _f(at), kind="step")


def linear_schedule(start, end, t0, t1) -> Schedule:
  """``start`` until t0, linear to ``end`` at t1, then ``end``."""
  if not (float(t1) >= float(t0) >= 0 and math.isfinite(float(t1))):
    raise ValueError(f"linear_schedule: need 0 <= t0 <= t1 env steps, got t0={t0!r}, t1={t1!r}")
  return Schedule(_f(start), _f(end), _f(t0), _f(t1), kind="linear")


def check(curriculum: dict[str, Schedule] | None) -> None:
  """Raises a ValueError naming a schedule of an env factor (EnvParams) whose start or end value
  is outside the factor's range (factors.PARAM_RANGES); other names (a toy env's params) and
  traced values are not checked here (``apply`` names unknown factors)."""
  names = {f.name for f in dataclasses.fields(EnvParams)}
  for name, s in (curriculum or {}).items():
    if name not in names:
      continue
    for which in ("start", "end"):
      try:
        check_values({name: getattr(s, which)}, what="curriculum factor")
      except ValueError as e:
        raise ValueError(f"curriculum {name}: {which} value: {e}") from None


def apply(params, curriculum: dict[str, Schedule] | None, env_steps):
  """``params`` with each scheduled factor set to its value at ``env_steps`` (a traced int)."""
  if not curriculum:
    return params
  names = {f.name for f in dataclasses.fields(params)}
  unknown = set(curriculum) - names
  if unknown:
    raise ValueError(f"curriculum for unknown factor(s) {sorted(unknown)}; known: {sorted(names)}")
  check(curriculum)
  return params.replace(**{k: s(env_steps).astype(jnp.float32) for k, s in curriculum.items()})


def parse(spec: str) -> Schedule:
  """A schedule from its text form, as the command line takes it:

      step:START:END:AT            START before env step AT, END from AT on
      linear:START:END:T0:T1       START until T0, straight to END at T1, then END
  """
  parts = str(spec).split(":")
  kind, nums = parts[0], parts[1:]
  want = {"step": 3, "linear": 4}
  if kind not in want:
    raise ValueError(f"schedule {spec!r}: kind must be one of {list(want)}, got {kind!r} "
                     "(forms: step:START:END:AT, linear:START:END:T0:T1)")
  if len(nums) != want[kind]:
    raise ValueError(f"schedule {spec!r}: {kind} takes {want[kind]} numbers after the kind, "
                     f"got {len(nums)} (forms: step:START:END:AT, linear:START:END:T0:T1)")
  try:
    vals = [float(x) for x in nums]
  except ValueError:
    raise ValueError(f"schedule {spec!r}: every field after the kind must be a number") from None
  return step_schedule(*vals) if kind == "step" else linear_schedule(*vals)


def spec(schedule: Schedule) -> str:
  """The text form of ``schedule`` (``parse(spec(s))`` equals ``s``); concrete values only."""
  # the shortest decimal that gives the float32 value back (1.6, not 1.600000023841858)
  f = lambda x: repr(float(np.format_float_positional(np.float32(x), unique=True)))
  if schedule.kind == "step":
    return f"step:{f(schedule.start)}:{f(schedule.end)}:{f(schedule.t1)}"
  return (f"linear:{f(schedule.start)}:{f(schedule.end)}:{f(schedule.t0)}:"
          f"{f(schedule.t1)}")


def constant_schedule(value) -> Schedule:
  """``value`` at every env step (a condition that schedules nothing, beside one that does)."""
  return Schedule(_f(value), _f(value), _f(0.0), _f(0.0), kind="linear")


@struct.dataclass
class Scheduled:
  """Train env params with per-condition schedules: ``params`` (EnvParams, or a toy env's
  params) and ``schedules`` {factor: Schedule}, every leaf possibly with a leading condition
  axis. The TD3 program takes it in place of the train params (``at`` gives the params at an
  env step); schedules of either kind stack, since both evaluate by one formula."""

  params: Any
  schedules: dict

  def at(self, env_steps):
    return apply(self.params, self.schedules, env_steps)


def params_at(train_params, env_steps):
  """The train env params at ``env_steps``: ``train_params`` itself, or a Scheduled's value."""
  return train_params.at(env_steps) if isinstance(train_params, Scheduled) else train_params

"""Conditions: the traced settings trained side by side in one program, as stacked params.

A condition is a dict of traced env factors (train and test env), ``eval_<factor>`` (test env
only), traced agent fields (e.g. infinite_bootstrap, expl_noise) and ``curriculum_<factor>``
(a schedule's text, curriculum.parse: that factor follows it in training; the test env keeps
the factor's default or ``eval_<factor>``); a run trains every condition x seed in one vmapped
program. Where a condition schedules a factor, the others of the run hold it constant at their
own value (curriculum.Scheduled), so curricula and fixed conditions share the program.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import jax
import jax.numpy as jnp

from envdesign_jax import curriculum as curriculum_lib
from envdesign_jax.factors import EnvParams, with_values
from envdesign_jax.td3 import TRACED_FIELDS, TD3Config, agent_params


def _param_fields(params) -> list[str]:
  return [f.name for f in dataclasses.fields(params)]


def _with(params, values: dict):
  """``params`` with ``values`` set, range-checked (factors.with_values for EnvParams)."""
  if isinstance(params, EnvParams):
    return with_values(params, **values)           # raises a ValueError naming a bad value
  return params.replace(**{k: jnp.asarray(v, jnp.float32) for k, v in values.items()})


CURRICULUM_PREFIX = "curriculum_"


def _schedule(key: str, text) -> curriculum_lib.Schedule:
  """The condition's schedule of ``key`` (curriculum_<factor>), range-checked, as a linear
  schedule (both kinds evaluate alike, curriculum.Schedule; one kind stacks)."""
  factor = key[len(CURRICULUM_PREFIX):]
  try:
    s = curriculum_lib.parse(text)
    curriculum_lib.check({factor: s})
  except ValueError as e:
    raise ValueError(f"condition key {key}: {e}") from None
  return curriculum_lib.Schedule(s.start, s.end, s.t0, s.t1, kind="linear")


def _stack(trees):
  return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *trees)


def condition_params(env, config: TD3Config, eval_kwargs: dict | None,
                     conditions: Sequence[dict] | None):
  """(train_params, eval_params, agent_params), each with a leading condition axis; the train
  params are a curriculum.Scheduled where a condition schedules a factor (curriculum_<factor>).

  ``eval_kwargs``: traced env factors of the test env for every condition (e.g. survival_bonus
  0). Each condition dict may set traced env factors (train and test), ``eval_<factor>`` (test
  only), ``curriculum_<factor>`` (a schedule's text: training only) and the agent's traced
  fields (e.g. infinite_bootstrap, expl_noise).
  """
  base = env.default_params
  fields = _param_fields(base)
  eval_kwargs = dict(eval_kwargs or {})
  bad = set(eval_kwargs) - set(fields)
  if bad:
    raise ValueError(f"unknown eval env factor(s) {sorted(bad)}; traced env factors: {fields}")
  conditions = list(conditions) if conditions else [{}]
  allowed = (set(fields) | {"eval_" + f for f in fields} | set(TRACED_FIELDS)
             | {CURRICULUM_PREFIX + f for f in fields})
  for c in conditions:
    bad = set(c) - allowed
    if bad:
      raise ValueError(f"unknown condition key(s) {sorted(bad)}; allowed: env factors "
                       f"{fields}, eval_<factor>, curriculum_<factor>, agent fields "
                       f"{list(TRACED_FIELDS)}")
  scheduled = sorted({k[len(CURRICULUM_PREFIX):] for c in conditions for k in c
                      if k.startswith(CURRICULUM_PREFIX)})
  train_ps, eval_ps, agent_ps, schedules = [], [], [], []
  for c in conditions:
    both = sorted(f for f in scheduled if f in c and CURRICULUM_PREFIX + f in c)
    if both:
      raise ValueError(f"condition {c}: factor(s) {both} are both set and scheduled "
                       f"(curriculum_<factor>); the schedule would override the value in "
                       "training: set each factor one way")
    train_p = _with(base, {k: v for k, v in c.items() if k in fields})
    schedules.append({f: (_schedule(CURRICULUM_PREFIX + f, c[CURRICULUM_PREFIX + f])
                          if CURRICULUM_PREFIX + f in c
                          else curriculum_lib.constant_schedule(getattr(train_p, f)))
                      for f in scheduled})
    eval_values = {**{k: v for k, v in c.items() if k in fields}, **eval_kwargs,
                   **{k[5:]: v for k, v in c.items() if k.startswith("eval_")}}
    train_ps.append(train_p)
    eval_ps.append(_with(base, eval_values))
    agent_ps.append(agent_params(config, **{k: v for k, v in c.items() if k in TRACED_FIELDS}))
  train = _stack(train_ps)
  if scheduled:
    train = curriculum_lib.Scheduled(train, _stack(schedules))
  return train, _stack(eval_ps), _stack(agent_ps)


def condition_label(c: dict) -> str:
  """The condition's name in curves and plots: ``k=v,k=v``, or ``default``."""
  return ",".join(f"{k}={v}" for k, v in c.items()) or "default"

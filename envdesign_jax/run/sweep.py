"""A sweep: conditions that may differ in STATIC options, grouped so that every group of
conditions sharing a static config trains as one program (train_run), the groups one after the
other on the same devices, each in a folder of its own under the sweep's folder.

    sweep("hopper", config, [{"action_repeat": 1}, {"action_repeat": 2},
                             {"action_repeat": 2, "kappa": 0.5}], seeds=range(5), out_dir=d)
    # -> d/action_repeat=1/ (1 condition), d/action_repeat=2/ (2 conditions in one program),
    #    d/curves.csv (every group's rows, a "group" column) and d/curves.png

A condition's keys are static env options (EnvConfig fields but the robot), static TD3 fields
(e.g. batch_size, hidden_sizes), or what train_run's conditions take (traced env factors,
``eval_<factor>``, traced agent fields). Rerunning the sweep trains only what is missing: each
group's train_run resumes its own folder.
"""
from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence

import pandas as pd

from envdesign_jax.factors import EnvConfig
from envdesign_jax.run.curves import plot_curves
from envdesign_jax.run.runner import RunResult, train_run
from envdesign_jax.td3 import STATIC_FIELDS, TD3Config

STATIC_ENV_OPTIONS = tuple(f.name for f in dataclasses.fields(EnvConfig) if f.name != "robot")


@dataclasses.dataclass(frozen=True)
class Group:
  """Conditions sharing one static config: ``env_options`` and ``agent_options`` (static),
  ``conditions`` (their traced parts, in the order given), ``label`` (the folder's name)."""

  env_options: tuple
  agent_options: tuple
  conditions: tuple

  @property
  def label(self) -> str:
    items = [f"{k}={_text(v)}" for k, v in self.env_options + self.agent_options]
    return ",".join(items) or "default"


def _text(v) -> str:
  return "-".join(str(x) for x in v) if isinstance(v, (tuple, list)) else str(v)


def _frozen(v):
  return tuple(v) if isinstance(v, list) else v


def group_conditions(conditions: Sequence[dict]) -> list[Group]:
  """The conditions split into groups of one static config each, in order of first appearance;
  within a group the conditions keep their order. Raises a ValueError naming a key that is
  static and also a traced name, or a static value that is unhashable."""
  groups: dict = {}
  for c in conditions or [{}]:
    env = tuple(sorted((k, _frozen(v)) for k, v in c.items() if k in STATIC_ENV_OPTIONS))
    agent = tuple(sorted((k, _frozen(v)) for k, v in c.items() if k in STATIC_FIELDS))
    traced = {k: v for k, v in c.items() if k not in STATIC_ENV_OPTIONS and k not in STATIC_FIELDS}
    try:
      groups.setdefault((env, agent), []).append(traced)
    except TypeError as e:
      raise ValueError(f"condition {c}: static option values must be numbers, strings, "
                       f"booleans or lists of them ({e})") from None
  return [Group(env, agent, tuple(cs)) for (env, agent), cs in groups.items()]


@dataclasses.dataclass
class SweepResult:
  curves: pd.DataFrame          # every group's rows, with a "group" column
  runs: dict                    # group label -> RunResult
  out_dir: str

  @property
  def finished(self) -> bool:
    return all(r.finished for r in self.runs.values())


def sweep(robot, config: TD3Config, conditions: Sequence[dict], seeds: Sequence[int] = (0,),
          out_dir: str = "runs/sweep", *, env_kwargs: dict | None = None, log=print,
          **train_kwargs) -> SweepResult:
  """Trains every condition x seed, one program per static group (see group_conditions), the
  groups one after the other. ``env_kwargs``: static env options of every group (a condition's
  own static options override them); ``train_kwargs`` go to train_run (eval_kwargs,
  segment_evals, max_minutes, checkpoint, ...). Returns a SweepResult; writes
  out_dir/curves.csv and curves.png beside the groups' folders."""
  groups = group_conditions(conditions)
  labels = [g.label for g in groups]
  if len(set(labels)) != len(labels):
    raise ValueError(f"two groups have the same folder name: {labels}")
  os.makedirs(out_dir, exist_ok=True)
  runs: dict[str, RunResult] = {}
  log = log or (lambda *_: None)
  for i, g in enumerate(groups):
    log(f"[sweep] group {i + 1}/{len(groups)}: {g.label} ({len(g.conditions)} condition(s))")
    cfg = dataclasses.replace(config, **dict(g.agent_options))
    env_opts = {**dict(env_kwargs or {}), **dict(g.env_options)}
    runs[g.label] = train_run(robot, cfg, seeds, os.path.join(out_dir, g.label),
                              env_kwargs=env_opts or None,
                              conditions=[dict(c) for c in g.conditions], log=log,
                              **train_kwargs)
  frames = [r.curves.assign(group=label) for label, r in runs.items()]
  df = pd.concat(frames, ignore_index=True)
  df.to_csv(os.path.join(out_dir, "curves.csv"), index=False)
  both = df.assign(condition=df["group"] + " | " + df["condition"])
  plot_curves(both, os.path.join(out_dir, "curves.png"), f"{robot}: sweep over {len(groups)} "
              "program(s)")
  return SweepResult(df, runs, out_dir)

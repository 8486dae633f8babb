"""TD3's settings: ``TD3Config``, each field tagged once as static or traced; the traced ones
become the leaves of ``AgentParams``; the run-size presets.

Static fields shape the program (one value per compiled program); traced fields become
``AgentParams`` leaves and, like every ``EnvParams`` leaf, may differ across a vmapped batch.
A field's metadata also carries its command-line flag and help (the train CLI is generated
from it).
"""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

# what each traced agent field allows: (lo, hi, in words); checked in TD3Config and agent_params
TRACED_RANGES = {
    "discount": (0.0, 1.0, "a number in [0, 1]"),
    "tau": (0.0, 1.0, "a number in [0, 1]"),
    "actor_lr": (0.0, math.inf, "a finite number >= 0"),
    "critic_lr": (0.0, math.inf, "a finite number >= 0"),
    "expl_noise": (0.0, math.inf, "a finite number >= 0"),
    "policy_noise": (0.0, math.inf, "a finite number >= 0"),
    "noise_clip": (0.0, math.inf, "a finite number >= 0"),
    "infinite_bootstrap": (0.0, 1.0, "true or false (1 or 0)"),
    "repeat": (1.0, math.inf, "an integer >= 1 (and <= max_repeat)"),
}


def check_agent_values(values: dict) -> None:
  """Raises a ValueError naming the first traced agent value (scalar or array) outside its range
  (TRACED_RANGES); values traced inside jit are not checked."""
  for name, v in values.items():
    if isinstance(v, jax.core.Tracer):
      continue
    lo, hi, allowed = TRACED_RANGES[name]
    try:
      a = np.asarray(jax.device_get(v), dtype=np.float64)
    except (TypeError, ValueError):
      raise ValueError(f"{name} must be {allowed}, got {v!r}") from None
    ok = bool(np.all(np.isfinite(a)) and np.all(a >= lo) and np.all(a <= hi))
    if name == "infinite_bootstrap":
      ok = ok and bool(np.all((a == 0) | (a == 1)))
    if name == "repeat":
      ok = ok and bool(np.all(a == np.round(a)))
    if not ok:
      shown = v if isinstance(v, (int, float, str)) else a.tolist()
      raise ValueError(f"{name} must be {allowed}, got {shown!r}")


def _field(default, kind: str, help: str, flag: str | None = "", preset: bool = False):
  """A TD3Config field: ``kind`` "static" or "traced"; ``flag`` the CLI flag ("" = the field's
  name with dashes, None = none generated); ``preset`` whether the run-size presets set it (the
  flag then defaults to the preset)."""
  return dataclasses.field(default=default, metadata={"kind": kind, "help": help, "flag": flag,
                                                      "preset": preset})


@dataclasses.dataclass(frozen=True)
class TD3Config:
  """Settings of a TD3 run. Defaults are the study's full-size settings; step counts in ENV steps.

  With an env that repeats actions (``action_repeat`` AR), one agent step = AR env steps and
  one gradient update per agent step; the step counts must be multiples of AR * policy_freq.
  With ``max_repeat`` N >= 1 (and an env of action_repeat 1) the program is stepped by env
  steps instead and the repeat is each run's traced ``repeat`` (1..N; td3.repeat): runs of
  different repeats train side by side in one program, evaluated every ``eval_every`` env
  steps whatever their repeat.
  Note that TD3's reference main.py bootstraps time limits (``infinite_bootstrap`` True); the
  study's baseline, and the default here, treats the time limit as an ending.
  """

  total_steps: int = _field(1_000_000, "static", "env steps per run", flag="steps", preset=True)
  start_steps: int = _field(25_000, "static", "env steps of uniform random actions before "
                            "learning (no updates then; TD3 reference 25000)", preset=True)
  eval_every: int = _field(5_000, "static", "env steps between evaluations (one also at step 0)",
                           preset=True)
  eval_episodes: int = _field(10, "static", "deterministic test episodes per evaluation, run in "
                              "parallel", preset=True)
  eval_max_steps: int | None = _field(None, "static", "cap on a test episode's agent steps "
                                      "(default: the env's time limit)")
  batch_size: int = _field(100, "static", "minibatch size")
  buffer_size: int | None = _field(None, "static", "replay capacity in transitions (default: "
                                   "the whole run)")
  hidden_sizes: tuple[int, ...] = _field((256, 256), "static", "hidden layer sizes of actor and "
                                         "critics, comma separated", flag="hidden", preset=True)
  policy_freq: int = _field(2, "static", "critic updates per actor/target update")
  extra_dims: int = _field(0, "static", "hook: the last extra_dims obs entries are fed to every "
                           "layer (0: off)", flag=None)
  max_repeat: int = _field(0, "static", "0: the env's own action_repeat (static); N >= 1: the "
                           "program steps by env steps and each run holds its actions for its "
                           "own traced repeat (1..N) env steps, so action repeats share one "
                           "program (env action_repeat must be 1)")
  discount: float = _field(0.99, "traced", "discount gamma")
  tau: float = _field(0.005, "traced", "target update rate")
  actor_lr: float = _field(1e-3, "traced", "Adam learning rate of the actor")
  critic_lr: float = _field(1e-3, "traced", "Adam learning rate of the critics")
  expl_noise: float = _field(0.1, "traced", "std of the Gaussian exploration noise (the study "
                             "uses 0.2 for PD control)")
  policy_noise: float = _field(0.2, "traced", "target policy smoothing noise std")
  noise_clip: float = _field(0.5, "traced", "target policy smoothing clip")
  infinite_bootstrap: bool = _field(False, "traced", "bootstrap through time-limit endings "
                                    "(target r + gamma Q(s')) instead of treating them as "
                                    "terminal; falls are always terminal")
  repeat: int = _field(1, "traced", "env steps each action is held for (one agent step, one "
                       "critic update) in a max_repeat program; needs max_repeat >= repeat")

  def __post_init__(self):
    object.__setattr__(self, "hidden_sizes", tuple(int(h) for h in self.hidden_sizes))
    def need(ok, what):
      if not ok:
        raise ValueError(what)
    for name in ("total_steps", "eval_every", "eval_episodes", "batch_size", "policy_freq"):
      v = getattr(self, name)
      need(isinstance(v, int) and v >= 1, f"{name} must be an int >= 1, got {v!r}")
    need(isinstance(self.start_steps, int) and 0 <= self.start_steps <= self.total_steps,
         f"start_steps must be an int in [0, total_steps={self.total_steps}], "
         f"got {self.start_steps!r}")
    need(self.total_steps % self.eval_every == 0,
         f"total_steps ({self.total_steps}) must be a multiple of eval_every ({self.eval_every})")
    need(self.buffer_size is None or (isinstance(self.buffer_size, int) and self.buffer_size >= 1),
         f"buffer_size must be None or an int >= 1, got {self.buffer_size!r}")
    need(self.eval_max_steps is None or (isinstance(self.eval_max_steps, int)
                                         and self.eval_max_steps >= 1),
         f"eval_max_steps must be None or an int >= 1, got {self.eval_max_steps!r}")
    need(len(self.hidden_sizes) >= 1 and min(self.hidden_sizes) >= 1,
         f"hidden_sizes must be one or more positive ints, got {self.hidden_sizes!r}")
    need(isinstance(self.extra_dims, int) and self.extra_dims >= 0,
         f"extra_dims must be an int >= 0, got {self.extra_dims!r}")
    need(isinstance(self.max_repeat, int) and self.max_repeat >= 0,
         f"max_repeat must be an int >= 0, got {self.max_repeat!r}")
    check_agent_values({k: getattr(self, k) for k in TRACED_RANGES})
    need(self.repeat <= max(self.max_repeat, 1),
         f"repeat ({self.repeat!r}) must be <= max_repeat ({self.max_repeat}); repeat > 1 needs "
         "a max_repeat program (max_repeat >= repeat)")

  def to_dict(self) -> dict:
    d = dataclasses.asdict(self)
    d["hidden_sizes"] = list(self.hidden_sizes)
    return d

  @classmethod
  def from_dict(cls, d: dict) -> TD3Config:
    return cls(**{k: (tuple(v) if k == "hidden_sizes" else v) for k, v in d.items()})


FIELDS = dataclasses.fields(TD3Config)
STATIC_FIELDS = tuple(f.name for f in FIELDS if f.metadata["kind"] == "static")
TRACED_FIELDS = tuple(f.name for f in FIELDS if f.metadata["kind"] == "traced")

AgentParams = struct.dataclass(type("AgentParams", (), {
    "__module__": __name__,
    "__doc__": "The traced agent settings, one float32 leaf per traced TD3Config field "
               f"({', '.join(TRACED_FIELDS)}; infinite_bootstrap 1.0 = bootstrap through "
               "time-limit endings); a batch of them trains several settings.",
    "__annotations__": {name: jax.Array for name in TRACED_FIELDS}}))


def agent_params(config: TD3Config, **overrides) -> AgentParams:
  """AgentParams from a config's traced fields. ``overrides`` may give arrays (a batch of
  settings); every leaf is then broadcast to their common shape, ready for vmap."""
  vals = {k: getattr(config, k) for k in TRACED_FIELDS}
  unknown = set(overrides) - set(TRACED_FIELDS)
  if unknown:
    raise ValueError(f"unknown agent parameter(s) {sorted(unknown)}; traced: {TRACED_FIELDS}")
  check_agent_values(overrides)
  r = overrides.get("repeat")
  if r is not None and not isinstance(r, jax.core.Tracer):
    top = max(config.max_repeat, 1)
    if float(np.max(np.asarray(jax.device_get(r), np.float64))) > top:
      raise ValueError(f"repeat must be <= max_repeat ({config.max_repeat}) of this program, "
                       f"got {np.asarray(jax.device_get(r)).tolist()!r}")
  vals.update(overrides)
  vals = {k: jnp.asarray(v, jnp.float32) for k, v in vals.items()}
  shape = jnp.broadcast_shapes(*(v.shape for v in vals.values()))
  return AgentParams(**{k: jnp.broadcast_to(v, shape) for k, v in vals.items()})


@dataclasses.dataclass(frozen=True)
class Preset:
  """A run size: how many seeds, evaluation periods per segment, and the TD3 settings."""

  seeds: int
  segment_evals: int
  config: TD3Config


PRESETS = {
    # The study: TD3 reference settings and the paper's budget (TD3Config's defaults).
    "full": Preset(seeds=10, segment_evals=20, config=TD3Config()),
    # A CPU demonstration: scaled down everywhere (networks included) to finish in minutes.
    "small": Preset(seeds=2, segment_evals=2, config=TD3Config(
        total_steps=20_000, start_steps=2_000, eval_every=2_000, eval_episodes=5,
        hidden_sizes=(64, 64))),
}

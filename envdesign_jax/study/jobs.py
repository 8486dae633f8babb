"""The study's runs as jobs: one job is one condition of one robot, its options put in a
canonical form (values equal to the defaults dropped), so that the same run asked for by two
sections (every section's baseline, kappa = 0, lambda = 1, AR = 1, ...) is trained once.

Jobs that share a static config (robot, static env options, static TD3 fields, representation)
train as ONE program (a curriculum is a condition's traced ``curriculum_<factor>``, so curricula
share the program of the fixed conditions): run.sweep's grouping (group_conditions), one run folder
per group under ``<out>/runs/<robot>/``, named by the group's static options and a hash of what
it holds. A job is done when some finished folder there holds it (same TD3 config, seeds,
options and asset: robots.asset_digest; a pre-trained representation compared by the actor it
names, not by where that lay: run.representation.same_actor): rerunning trains only what is
missing, also in a moved tree.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os

import pandas as pd

from envdesign_jax.factors import EnvConfig
from envdesign_jax.robots import asset_digest, other_asset
from envdesign_jax.run import (
  condition_label,
  curriculum_specs,
  group_conditions,
  make_env,
  run_info,
)
from envdesign_jax.run.conditions import CURRICULUM_PREFIX
from envdesign_jax.run.folder import identity_diff, norm
from envdesign_jax.run.representation import actor_key
from envdesign_jax.run.sweep import STATIC_ENV_OPTIONS
from envdesign_jax.study.sections import BASELINE, PERIOD, Condition
from envdesign_jax.td3 import STATIC_FIELDS, TRACED_FIELDS, TD3Config

_ENV_DEFAULTS: dict = {}


def _env_defaults(robot: str) -> dict:
  """The robot's default traced factors (Humanoid's survival bonus is 2, the others' 1)."""
  if robot not in _ENV_DEFAULTS:
    p = make_env(robot).default_params
    _ENV_DEFAULTS[robot] = {f.name: float(getattr(p, f.name)) for f in dataclasses.fields(p)}
  return _ENV_DEFAULTS[robot]


def _same(a, b) -> bool:
  if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
    return list(a) == list(b)
  return a == b


@dataclasses.dataclass(frozen=True)
class Job:
  """One condition x every seed: ``static_env``, ``static_agent`` and ``traced`` are sorted
  (key, value) tuples (a curriculum is in ``traced``, as ``curriculum_<factor>``:
  its schedule's text); ``representation`` a resolved spec or None."""

  robot: str
  static_env: tuple = ()
  static_agent: tuple = ()
  traced: tuple = ()
  representation: str | None = None

  @property
  def group_key(self):
    return (self.robot, self.static_env, self.static_agent, self.representation)

  def config(self, base: TD3Config) -> TD3Config:
    return dataclasses.replace(base, **dict(self.static_agent))

  def record(self, base: TD3Config, seeds) -> dict:
    """What config.json of a folder holding this job says (folder.IDENTITY_KEYS but the
    conditions), in json form."""
    return norm({
        "robot": self.robot, "asset": asset_digest(self.robot),
        "td3": self.config(base).to_dict(), "seeds": list(seeds),
        "env_kwargs": dict(self.static_env), "eval_kwargs": {},
        "curriculum": {}, "representation": self.representation})


def fit_to_repeat(base: TD3Config, repeat: int) -> dict:
  """Static TD3 overrides making the step counts multiples of repeat * policy_freq (needed for
  AR = 3: 5000 and 1M are not multiples of 6): eval_every and start_steps rounded down to
  multiples, total_steps = the same number of evaluations of the new period."""
  unit = repeat * base.policy_freq
  if base.eval_every % unit == 0 and base.start_steps % unit == 0:
    return {}
  every = max(unit, base.eval_every // unit * unit)
  return {"eval_every": every, "start_steps": base.start_steps // unit * unit,
          "total_steps": base.total_steps // base.eval_every * every}


def make_job(robot: str, cond: Condition, base: TD3Config) -> Job:
  """The canonical job of ``cond`` on ``robot`` (placeholders must be resolved already)."""
  env_defaults = _env_defaults(robot)
  config_defaults = EnvConfig()
  static_env, static_agent, traced = {}, {}, {}
  opts = dict(cond.options)
  for k, v in opts.items():
    if k in STATIC_ENV_OPTIONS:
      if not _same(v, getattr(config_defaults, k)):
        static_env[k] = v
    elif k in STATIC_FIELDS:
      if not _same(v, getattr(base, k)):
        static_agent[k] = list(v) if isinstance(v, tuple) else v
    elif k in TRACED_FIELDS:
      if float(v) != float(getattr(base, k)):
        traced[k] = float(v)
    elif k.startswith("eval_") and k[5:] in env_defaults:
      if float(v) != float(opts.get(k[5:], env_defaults[k[5:]])):
        traced[k] = float(v)
    elif k in env_defaults:
      if float(v) != env_defaults[k]:
        traced[k] = float(v)
    else:
      raise ValueError(f"condition {cond.name!r}: unknown option {k!r}")
  if static_env.get("action_repeat", 1) > 1:
    static_agent.update(fit_to_repeat(dataclasses.replace(base, **static_agent),
                                      static_env["action_repeat"]))
  cur = curriculum_specs(cond.curriculum) if cond.curriculum else {}
  clash = sorted(k for k in cur if k in traced)
  if clash:
    raise ValueError(f"condition {cond.name!r}: factor(s) {clash} are both set and scheduled")
  traced.update({CURRICULUM_PREFIX + k: v for k, v in cur.items()})
  return Job(robot, tuple(sorted(static_env.items())),
             tuple(sorted((k, tuple(v) if isinstance(v, list) else v)
                          for k, v in static_agent.items())),
             tuple(sorted(traced.items())), cond.representation)


# stand-ins for what stage 1 gives a stage-2 condition: the baseline's gait period (a traced
# value, not the env's default 1.0, so the job keeps it as the period found is kept) and actor
PERIOD_STANDIN = 0.5
BASELINE_STANDIN = "<the trained baseline's actor>"


def standin_job(robot: str, cond: Condition, base: TD3Config) -> Job:
  """A stage-2 condition's job with stand-ins for what its trained baseline gives: its static
  config (the grouping, --plan) and, where it reads no actor of the baseline (phase: the period
  is a traced factor), its program too (study.train.stage2_ahead compiles it ahead)."""
  opts = {k: (PERIOD_STANDIN if v == PERIOD else v) for k, v in cond.options.items()}
  rep = BASELINE_STANDIN if cond.representation == BASELINE else cond.representation
  return make_job(robot, dataclasses.replace(cond, options=opts, representation=rep), base)


def static_form(job: Job, base: TD3Config) -> Job | None:
  """``job`` as the static programs trained it before a factor became traced; runs trained that
  way are found for it (locate) and not trained again. None if no factor of it changed form.

  - A held job (max_repeat: its repeat traced, td3.repeat): an env of action_repeat = its
    repeat, the step counts fitted to it (fit_to_repeat). They are the same run where
    k x policy_freq divides the step counts (AR 2 and 4 at the study's 5000 / 25000); for AR 3
    the static form's counts were rounded down to multiples of 6 (evaluations every 4998 env
    steps, 2 agent steps fewer of start phase), so its numbers differ as another draw would.
  - "No contacts" (the traced contact_flags = 0, 6177b84): the env option contacts=False,
    whose observation lacks the flags. The same condition, not the same draw: the traced
    switch zeroes the flags and the first layers' rows that read them and scales those layers
    to the inputs kept (td3.networks), so a run at 0 is distributed as one without the flags,
    but its initial weights come from other draws (tests/td3/test_contact_switch.py)."""
  agent, traced, env = dict(job.static_agent), dict(job.traced), dict(job.static_env)
  changed = False
  if "max_repeat" in agent:
    del agent["max_repeat"]
    k = int(traced.pop("repeat", 1))
    if k > 1:
      env["action_repeat"] = k
      agent.update(fit_to_repeat(dataclasses.replace(base, **agent), k))
    changed = True
  if traced.get("contact_flags") == 0.0 and "contacts" not in env:
    del traced["contact_flags"]
    env["contacts"] = False
    changed = True
  if not changed:
    return None
  return Job(job.robot, tuple(sorted(env.items())), tuple(sorted(agent.items())),
             tuple(sorted(traced.items())), job.representation)


def group_jobs(jobs) -> list[list[Job]]:
  """Jobs split into programs: run.sweep's grouping of their options (one static config per
  group), with the representation (which shapes the program too) and the robot apart; order of
  first appearance, the baseline (no traced options) first in its group."""
  by_key: dict = {}
  for j in dict.fromkeys(jobs):              # distinct, in order
    by_key.setdefault(j.group_key, []).append(j)
  out = []
  for members in by_key.values():
    # the sweep's grouping of the static options must agree (one group per static config)
    opts = [{**dict(j.static_env), **dict(j.static_agent), **dict(j.traced)} for j in members]
    assert len(group_conditions(opts)) == 1
    out.append(sorted(members, key=lambda j: len(j.traced) > 0))
  return out


def folder_name(group: list[Job], base: TD3Config, seeds) -> str:
  """``<static options>[+representation]-<hash>``: the hash of everything that makes
  the folder's run (record and the conditions), so the same group always gets the same folder."""
  j = group[0]
  label = ",".join(f"{k}={'-'.join(map(str, v)) if isinstance(v, tuple) else v}"
                   for k, v in j.static_env + j.static_agent
                   if k not in ("eval_every", "start_steps", "total_steps")) or "default"
  if j.representation:
    label += "+representation"
  record = {**j.record(base, seeds), "representation": actor_key(j.representation)}
  blob = json.dumps([record, [list(x.traced) for x in group]], sort_keys=True)
  return f"{label}-{hashlib.sha1(blob.encode()).hexdigest()[:8]}"


@dataclasses.dataclass
class Folder:
  """A run folder under <out>/runs/<robot>: its record, curves and progress."""

  path: str
  record: dict
  curves: pd.DataFrame | None
  n_evals: int          # evaluations done (per condition and seed; 0 if none)
  n_total: int          # evaluations of a finished run

  @property
  def finished(self) -> bool:
    return self.n_evals == self.n_total

  def holds(self, job: Job, base: TD3Config, seeds) -> bool:
    want = job.record(base, seeds)
    if [k for k in identity_diff(self.record, want) if k != "conditions"]:
      return False
    return dict(job.traced) in norm(self.record["conditions"])

  def traced_of(self, job: Job) -> dict:
    """The condition that stands for ``job`` here: its own, or, in a folder of its static
    form (static_form), that form's: without the repeat in a folder of no held program (its
    env's action_repeat stands for it), without contact_flags in one of contacts=False."""
    own, conds = dict(job.traced), norm(self.record["conditions"])
    if own in conds:
      return own
    out = dict(own)
    if not self.record["td3"].get("max_repeat"):
      out.pop("repeat", None)
    if self.record.get("env_kwargs", {}).get("contacts") is False:
      out.pop("contact_flags", None)
    return out

  def condition_index(self, job: Job) -> int:
    return norm(self.record["conditions"]).index(self.traced_of(job))


_READ: dict = {}


def _mtime(path: str) -> float | None:
  return os.path.getmtime(path) if os.path.exists(path) else None


def read_folder(path: str) -> Folder | None:
  """The Folder at ``path`` (None without a config.json); re-read only when its config.json or
  curves.csv changed (every job of a call looks through every folder)."""
  cfg = os.path.join(path, "config.json")
  if not os.path.isfile(cfg):
    return None
  key = (_mtime(cfg), _mtime(os.path.join(path, "curves.csv")))
  if path not in _READ or _READ[path][0] != key:
    _READ[path] = (key, _read_folder(path, cfg))
  return _READ[path][1]


def _read_folder(path: str, cfg: str) -> Folder:
  with open(cfg) as f:
    record = json.load(f)
  td3 = record["td3"]
  n_total = td3["total_steps"] // td3["eval_every"] + 1
  curves, n = None, 0
  if os.path.isfile(os.path.join(path, "curves.csv")):
    curves = pd.read_csv(os.path.join(path, "curves.csv"))
    runs = len(record["conditions"]) * len(record["seeds"])
    n = len(curves) // max(runs, 1) if len(curves) % max(runs, 1) == 0 else 0
  return Folder(path, record, curves, n, n_total)


def scan(out: str, robot: str) -> list[Folder]:
  """Every run folder of ``robot`` under ``out``/runs, finished ones first."""
  root = os.path.join(out, "runs", robot)
  found = [read_folder(os.path.join(root, d)) for d in sorted(os.listdir(root))] \
      if os.path.isdir(root) else []
  return sorted([f for f in found if f is not None], key=lambda f: not f.finished)


def other_physics(out: str, robot: str) -> list[Folder]:
  """The run folders of ``robot`` under ``out``/runs trained on another assets/<robot>.xml than
  the one the envs load now (their "asset", robots.asset_digest): no job is found in them."""
  return [f for f in scan(out, robot) if other_asset(robot, f.record)]


def trained_id(path: str) -> str:
  """Which training a run folder holds: when its first call started (run_info.json restarts
  when a run is replaced, not when it resumes); "" without a record or with one unreadable."""
  try:
    records = run_info.read(path)
  except (OSError, ValueError):
    return ""
  return str(records[0].get("started_utc", "")) if records else ""


def locate(job: Job, out: str, base: TD3Config, seeds) -> Folder | None:
  """The folder holding ``job`` (a finished one if any, else the furthest along), or None; a
  job is also found in a folder of its static form (static_form: held, no contacts). Of
  several that hold it as far, the one trained first (trained_id, a folder without a record
  first; then by name): a later copy, such as a baseline trained again as a stage's source
  (stage_source), does not move what the sections report."""
  forms = [job] + [f for f in [static_form(job, base)] if f is not None]
  found = [f for f in scan(out, job.robot) if any(f.holds(j, base, seeds) for j in forms)]
  if not found:
    return None
  # a finished run of the job's own form before one of its static form
  rank = {f.path: (f.finished, f.holds(job, base, seeds), f.n_evals) for f in found}
  best = max(rank.values())
  tied = [f for f in found if rank[f.path] == best]
  return tied[0] if len(tied) == 1 else \
      min(tied, key=lambda f: (trained_id(f.path), os.path.basename(f.path)))


def stage_source(job: Job, out: str, base: TD3Config, seeds, cached: dict) -> Folder | None:
  """The folder a later stage reads the policies of ``job`` (its section's baseline) from:
  the one its stages.json entry ``cached`` names while that holds ``job`` finished (a copy
  trained again for its checkpoints, beside the one locate reports), else locate's."""
  folder = locate(job, out, base, seeds)
  name = cached.get("folder")
  if folder is not None and folder.finished and name and name != os.path.basename(folder.path):
    kept = read_folder(os.path.join(out, "runs", job.robot, name))
    if kept is not None and kept.finished and kept.holds(job, base, seeds):
      return kept
  return folder


def job_curves(job: Job, folder: Folder) -> pd.DataFrame:
  """The curves rows of ``job`` in ``folder`` (its condition column as train_run wrote it)."""
  if folder.curves is None or folder.n_evals == 0:
    return pd.DataFrame()
  label = condition_label(folder.traced_of(job))
  return folder.curves[folder.curves["condition"].astype(str) == label]

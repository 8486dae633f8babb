"""The host side of a training run: a run folder, checkpoints, resume, curves, a plot, progress.

``train_run`` trains every seed (and every condition) of a run in one vmapped program, one
jitted call per evaluation period, and between segments of ``segment_evals`` periods writes:

    <run_dir>/config.json      what was run (TD3 config, env options, seeds, conditions)
    <run_dir>/curves.csv       tidy: one row per condition, seed and evaluation
    <run_dir>/curves.png       test return, mean +- std over seeds, one line per condition
    <run_dir>/checkpoints/<n>  orbax: "agent" (actor/critic params, targets, Adam states),
                               "rest" (replay buffer, env states, keys, counters: what an exact
                               resume needs; off with checkpoint_buffer=False), "meta" (JSON:
                               evaluation periods done, the metrics so far)
    <run_dir>/timing.json      compile and run wall times, steps/s

A call on a folder with a checkpoint of the same run continues from it; the result equals an
uninterrupted run exactly (same compiled functions, same state, same keys).
"""
from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import shutil
import time
from typing import Any, Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from envdesign_jax.agents import probe_envs
from envdesign_jax.agents.td3 import TD3, TD3Config, TRACED_FIELDS, agent_params

METRIC_COLUMNS = ("env_steps", "test_return", "test_return_std", "test_length", "train_return",
                  "train_episodes", "critic_loss", "actor_loss")


# ----------------------------------------------------------------------------------------------
# Envs and conditions
# ----------------------------------------------------------------------------------------------


def make_env(robot: str, env_kwargs: dict | None = None):
  """``envdesign_jax.make(robot, **env_kwargs)``, or a probe env for ``probe:<name>``."""
  env_kwargs = dict(env_kwargs or {})
  if robot.startswith("probe:"):
    return probe_envs.make_probe(robot.split(":", 1)[1], **env_kwargs)
  import envdesign_jax
  return envdesign_jax.make(robot, **env_kwargs)


def _param_fields(params) -> list[str]:
  return [f.name for f in dataclasses.fields(params)]


def _with(params, values: dict):
  """``params`` with ``values`` replaced, range-checked by factors.make_params for EnvParams."""
  if values and not isinstance(params, probe_envs.ProbeParams):
    from envdesign_jax.factors import EnvParams, make_params
    if isinstance(params, EnvParams):
      make_params(**values)                        # raises a ValueError naming a bad value
  return params.replace(**{k: jnp.asarray(v, jnp.float32) for k, v in values.items()})


def _stack(trees):
  return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *trees)


def condition_params(env, config: TD3Config, eval_kwargs: dict | None,
                     conditions: Sequence[dict] | None):
  """(train_params, eval_params, agent_params), each with a leading condition axis.

  ``eval_kwargs``: traced env factors of the test env for every condition (e.g. survival_bonus
  0). Each condition dict may set traced env factors (train and test), ``eval_<factor>`` (test
  only) and the agent's traced fields (e.g. infinite_bootstrap, expl_noise).
  """
  base = env.default_params
  fields = _param_fields(base)
  eval_kwargs = dict(eval_kwargs or {})
  bad = set(eval_kwargs) - set(fields)
  if bad:
    raise ValueError(f"unknown eval env factor(s) {sorted(bad)}; traced env factors: {fields}")
  conditions = list(conditions) if conditions else [{}]
  allowed = set(fields) | {"eval_" + f for f in fields} | set(TRACED_FIELDS)
  tps, eps, aps = [], [], []
  for c in conditions:
    bad = set(c) - allowed
    if bad:
      raise ValueError(f"unknown condition key(s) {sorted(bad)}; allowed: env factors "
                       f"{fields}, eval_<factor>, agent fields {list(TRACED_FIELDS)}")
    tp = _with(base, {k: v for k, v in c.items() if k in fields})
    ev = {**{k: v for k, v in c.items() if k in fields}, **eval_kwargs,
          **{k[5:]: v for k, v in c.items() if k.startswith("eval_")}}
    tps.append(tp)
    eps.append(_with(base, ev))
    aps.append(agent_params(config, **{k: v for k, v in c.items() if k in TRACED_FIELDS}))
  return _stack(tps), _stack(eps), _stack(aps)


def condition_label(c: dict) -> str:
  return ",".join(f"{k}={v}" for k, v in c.items()) or "default"


# ----------------------------------------------------------------------------------------------
# The batched program: [condition, seed] leading axes
# ----------------------------------------------------------------------------------------------


class BatchedProgram:
  """Jitted, vmapped (conditions outer, seeds inner) ``init`` and ``chunk`` of one TD3, with the
  seed axis spread over ``devices`` (default: every device JAX sees, all hosts included).

  init(keys [S], tp [C]) -> state [C, S]; chunk(state, period, tp, ep, ap) -> (state, metrics
  [C, S]) runs evaluation period ``period`` (-1: only the step-0 evaluation); the state is
  donated. ``compile(state, tp, ep, ap)`` compiles ahead (once per shape) and returns seconds.

  On one device this is the plain vmapped program. On n > 1 devices both functions are
  ``shard_map``s over a one-axis ``Mesh`` ("runs"): each device runs the same vmapped program on
  its S / n seeds of every condition (the runs are independent, so nothing crosses devices);
  S must then be a multiple of n -- ``pad_seeds`` says how many seeds to add (train_run adds
  and drops them). The per-seed result does not depend on n.
  """

  AXIS = "runs"

  def __init__(self, td3: TD3, devices=None):
    from jax.sharding import Mesh, NamedSharding, PartitionSpec as P
    self.td3 = td3
    self.devices = list(jax.devices() if devices is None else devices)
    self.n_devices = len(self.devices)
    self.mesh = Mesh(np.array(self.devices), (self.AXIS,))
    init = jax.vmap(jax.vmap(td3.init, in_axes=(0, None)), in_axes=(None, 0))
    chunk = jax.vmap(jax.vmap(td3.run_chunk, in_axes=(0, None, None, None, None)),
                     in_axes=(0, None, 0, 0, 0))
    self._init_unsharded = init
    runs = P(None, self.AXIS)                      # [condition, seed, ...]: seeds split
    self.run_sharding = NamedSharding(self.mesh, runs)
    self.replicated = NamedSharding(self.mesh, P())
    if self.n_devices > 1:
      # check_vma off: nothing crosses devices, and the per-run loops start from constants
      init = jax.shard_map(init, mesh=self.mesh, in_specs=(P(self.AXIS), P()), out_specs=runs,
                           check_vma=False)
      chunk = jax.shard_map(chunk, mesh=self.mesh, in_specs=(runs, P(), P(), P(), P()),
                            out_specs=(runs, runs), check_vma=False)
    self._init = jax.jit(init)
    self._chunk = jax.jit(chunk, donate_argnums=0)
    self._compiled: dict = {}

  def pad_seeds(self, n_seeds: int) -> int:
    """How many seeds to add so that every device gets as many."""
    return -n_seeds % self.n_devices

  def describe(self, n_cond: int, n_seeds: int) -> str:
    """How the work is split, in words."""
    pad = self.pad_seeds(n_seeds)
    kinds = sorted({f"{d.platform}:{d.device_kind}" for d in self.devices})
    per = (n_seeds + pad) // self.n_devices
    text = (f"{n_cond} condition(s) x {n_seeds} seed(s) on {self.n_devices} device(s) "
            f"({', '.join(kinds)}; {jax.process_count()} process(es))")
    if self.n_devices > 1:
      text += (f": seeds split over the devices, {per} per device for each condition"
               + (f" ({pad} padding seed(s) added and dropped)" if pad else ""))
    return text

  def template(self, keys, tp):
    """The state's shapes for keys [S] (any S)."""
    return jax.eval_shape(self._init_unsharded, keys, tp)

  def place(self, tree, sharding=None):
    """``tree`` as global arrays laid out for the program (seeds split, or replicated)."""
    if self.n_devices == 1:
      return tree
    sh = sharding or self.run_sharding

    def put(x):
      if jax.process_count() == 1:
        return jax.device_put(x, sh)
      x = np.asarray(jax.device_get(x))
      return jax.make_array_from_callback(x.shape, sh, lambda idx: x[idx])
    return jax.tree.map(put, tree)

  def init(self, keys, tp):
    if self.n_devices > 1:
      keys = self.place(keys, jax.sharding.NamedSharding(self.mesh,
                                                         jax.sharding.PartitionSpec(self.AXIS)))
      tp = self.place(tp, self.replicated)
    return self._init(keys, tp)

  @staticmethod
  def _signature(args):
    leaves, treedef = jax.tree.flatten(args)
    return treedef, tuple((tuple(x.shape), str(x.dtype)) for x in leaves)

  def _lower_args(self, state, tp, ep, ap):
    if self.n_devices == 1:
      return state, tp, ep, ap
    shape = lambda sh: (lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=sh))
    return (jax.tree.map(shape(self.run_sharding), state),
            *(jax.tree.map(shape(self.replicated), t) for t in (tp, ep, ap)))

  def compile(self, state, tp, ep, ap) -> float:
    sig = self._signature((state, tp, ep, ap))
    if sig in self._compiled:
      return 0.0
    t = time.time()
    state, tp, ep, ap = self._lower_args(state, tp, ep, ap)
    self._compiled[sig] = self._chunk.lower(state, jnp.int32(0), tp, ep, ap).compile()
    return time.time() - t

  def chunk(self, state, period: int, tp, ep, ap):
    """One period. Over several hosts, pass tp/ep/ap laid out once by ``place(t, replicated)``
    (train_run does); on one host JAX moves them to the mesh itself."""
    f = self._compiled.get(self._signature((state, tp, ep, ap)), self._chunk)
    return f(state, jnp.int32(period), tp, ep, ap)


def fetch(tree):
  """Host numpy copies of (possibly sharded, possibly multi-host) arrays."""
  if jax.process_count() > 1:
    from jax.experimental import multihost_utils
    return multihost_utils.process_allgather(tree, tiled=True)
  return jax.device_get(tree)


_PROGRAMS: dict = {}


def curriculum_specs(curriculum: dict | None) -> dict:
  """{factor: schedule text} from {factor: Schedule or its text}; checks every schedule."""
  from envdesign_jax import curriculum as curriculum_lib
  out = {}
  for k, v in (curriculum or {}).items():
    out[k] = curriculum_lib.spec(v if isinstance(v, curriculum_lib.Schedule)
                                 else curriculum_lib.parse(v))
  return out


def get_program(robot: str, env_kwargs: dict | None, config: TD3Config,
                curriculum: dict | None = None, representation: str | None = None,
                devices=None):
  """(env, BatchedProgram) for a run, shared within the process so that repeated runs of the
  same robot, env options, config, curriculum and representation (resumes, tests, notebooks)
  compile once.

  curriculum: {traced factor: Schedule or its text (curriculum.parse)} over env steps.
  representation: ``RUN_DIR[:SEED][@STEP]`` of a trained run: that run's actor (condition 0,
  the given seed or its first, at checkpoint STEP or its latest), frozen and without its output
  layer, becomes the input of the new agent (td3.frozen_representation); recorded pinned down
  (resolve_representation).
  devices: the devices the seeds are spread over (default: all, see BatchedProgram).
  """
  from envdesign_jax import curriculum as curriculum_lib
  devices = list(jax.devices() if devices is None else devices)
  representation = resolve_representation(representation) if representation else None
  specs = curriculum_specs(curriculum)
  key = (robot, json.dumps(env_kwargs or {}, sort_keys=True), config,
         json.dumps(specs, sort_keys=True), representation, tuple(d.id for d in devices))
  if key not in _PROGRAMS:
    env = make_env(robot, env_kwargs)
    phi = pretrained_representation(representation) if representation else None
    cur = {k: curriculum_lib.parse(v) for k, v in specs.items()} or None
    if cur:
      curriculum_lib.apply(env.default_params, cur, 0)        # names an unknown factor
    _PROGRAMS[key] = (env, BatchedProgram(TD3(config, env, representation=phi,
                                              curriculum=cur), devices))
  return _PROGRAMS[key]


def resolve_representation(spec: str) -> str:
  """``RUN_DIR[:SEED][@STEP]`` pinned down as ``ABS_RUN_DIR:SEED@STEP`` (the seed defaults to
  the run's first, the step to its latest checkpoint), the form a run records, so that a resume
  or an evaluation rebuilds the same frozen representation."""
  body, at, step = spec.rpartition("@") if "@" in spec else (spec, "", "")
  run_dir, seed = body, ""
  head, sep, tail = body.rpartition(":")
  if sep and tail.isdigit():
    run_dir, seed = head, tail
  if not os.path.isfile(os.path.join(run_dir, "config.json")):
    raise ValueError(f"representation {spec!r}: {run_dir!r} is not a run folder (no "
                     "config.json); give RUN_DIR, RUN_DIR:SEED or RUN_DIR:SEED@STEP of a "
                     "trained run")
  with open(os.path.join(run_dir, "config.json")) as f:
    seeds = list(json.load(f)["seeds"])
  s = int(seed) if seed else seeds[0]
  if s not in seeds:
    raise ValueError(f"representation {spec!r}: seed {s} is not in that run's seeds {seeds}")
  if at:
    if not step.isdigit():
      raise ValueError(f"representation {spec!r}: STEP after '@' must be a checkpoint number")
    n = int(step)
  else:
    mngr = _manager(run_dir)
    n = mngr.latest_step()
    mngr.close()
    if n is None:
      raise ValueError(f"representation {spec!r}: {run_dir!r} has no checkpoint")
  return f"{os.path.abspath(run_dir)}:{s}@{n}"


def pretrained_representation(canonical: str):
  """The frozen representation phi(obs) of ``ABS_RUN_DIR:SEED@STEP`` (resolve_representation's
  form, which get_program passes)."""
  from envdesign_jax.agents.td3 import frozen_representation
  body, _, step = canonical.rpartition("@")
  run_dir, _, seed = body.rpartition(":")
  td3, agent, record = load_policies(run_dir, int(step))
  seeds = list(record["seeds"])
  actor = jax.tree.map(lambda x: np.asarray(x)[0, seeds.index(int(seed))], agent.actor)
  return frozen_representation(td3.nets, actor)


# ----------------------------------------------------------------------------------------------
# Checkpoints
# ----------------------------------------------------------------------------------------------


def _is_key(x) -> bool:
  return hasattr(x, "dtype") and jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)


def _to_saveable(tree) -> dict:
  """Leaves by position ("00000", ...), keys as raw data; empty arrays (orbax refuses them,
  MJX data has some) are left out and rebuilt from the template on restore."""
  out = {}
  for i, x in enumerate(jax.tree.leaves(tree)):
    if _is_key(x):
      x = jax.random.key_data(x)
    if x.size:
      out[f"{i:05d}"] = x
  return out


def _abstract(tree) -> dict:
  # restored onto this process's first device (every process reads the whole tree); the
  # caller lays it out for the program (BatchedProgram.place)
  sh = jax.sharding.SingleDeviceSharding(jax.local_devices()[0])
  out = {}
  for i, x in enumerate(jax.tree.leaves(tree)):
    if _is_key(x):
      x = jax.eval_shape(jax.random.key_data, x)
    if math.prod(x.shape):
      out[f"{i:05d}"] = jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=sh)
  return out


def _from_saved(template, saved: dict):
  leaves, treedef = jax.tree.flatten(template)
  new = []
  for i, x in enumerate(leaves):
    name = f"{i:05d}"
    if _is_key(x):
      new.append(jax.random.wrap_key_data(saved[name], impl=jax.random.key_impl(x)))
    elif name in saved:
      new.append(saved[name])
    else:
      new.append(jnp.zeros(x.shape, x.dtype))
  return jax.tree.unflatten(treedef, new)


def _manager(run_dir: str, max_to_keep: int = 2):
  import orbax.checkpoint as ocp
  return ocp.CheckpointManager(os.path.abspath(os.path.join(run_dir, "checkpoints")),
                               item_names=("agent", "rest", "meta"),
                               options=ocp.CheckpointManagerOptions(max_to_keep=max_to_keep))


def save_checkpoint(mngr, step: int, state, meta: dict, with_rest: bool = True):
  """Saves the agent (and, with ``with_rest``, the rest of the runner state) at ``step``."""
  import orbax.checkpoint as ocp
  items = {"agent": ocp.args.StandardSave(_to_saveable(state.agent)),
           "meta": ocp.args.JsonSave(meta)}
  if with_rest:
    items["rest"] = ocp.args.StandardSave(_to_saveable(state.replace(agent=None)))
  mngr.save(step, args=ocp.args.Composite(**items))
  mngr.wait_until_finished()


def restore_checkpoint(mngr, step: int, template, agent_only: bool = False):
  """(state or agent, meta) at ``step``; ``template`` gives the structure (arrays or shapes)."""
  import orbax.checkpoint as ocp
  items = {"agent": ocp.args.StandardRestore(_abstract(template.agent)),
           "meta": ocp.args.JsonRestore()}
  if not agent_only:
    items["rest"] = ocp.args.StandardRestore(_abstract(template.replace(agent=None)))
  r = mngr.restore(step, args=ocp.args.Composite(**items))
  agent = _from_saved(template.agent, r["agent"])
  if agent_only:
    return agent, r["meta"]
  rest = _from_saved(template.replace(agent=None), r["rest"])
  return rest.replace(agent=agent), r["meta"]


# ----------------------------------------------------------------------------------------------
# Curves and the plot
# ----------------------------------------------------------------------------------------------


def metrics_to_rows(metrics: dict, seeds, conditions, extra: dict) -> list[dict]:
  """metrics: name -> [n_evals, n_cond, n_seeds] numpy; returns tidy rows."""
  rows = []
  n_evals = np.asarray(metrics["env_steps"]).shape[0]
  for e in range(n_evals):
    for i, c in enumerate(conditions):
      for j, s in enumerate(seeds):
        row = {**extra, "condition": condition_label(c), **c, "seed": int(s)}
        for k in METRIC_COLUMNS:
          v = np.asarray(metrics[k])[e, i, j]
          row[k] = int(v) if k == "env_steps" else float(v)
        rows.append(row)
  return rows


def write_curves(run_dir: str, rows: list[dict], title: str = ""):
  """Writes curves.csv and curves.png (mean +- std over seeds per condition)."""
  import pandas as pd
  df = pd.DataFrame(rows)
  if jax.process_index() == 0:               # one writer when a sweep spans several hosts
    df.to_csv(os.path.join(run_dir, "curves.csv"), index=False)
    plot_curves(df, os.path.join(run_dir, "curves.png"), title)
  return df


def plot_curves(df, path: str, title: str = ""):
  import matplotlib
  matplotlib.use("Agg")
  import matplotlib.pyplot as plt
  fig, ax = plt.subplots(figsize=(6.4, 4.2))
  for cond, g in df.groupby("condition", sort=False):
    s = g.groupby("env_steps")["test_return"].agg(["mean", "std", "count"]).reset_index()
    sd = s["std"].fillna(0.0)
    ax.plot(s["env_steps"], s["mean"], label=f"{cond} ({int(s['count'].max())} seeds)")
    ax.fill_between(s["env_steps"], s["mean"] - sd, s["mean"] + sd, alpha=0.25)
  ax.set_xlabel("env steps")
  ax.set_ylabel("test return (mean of episodes)")
  ax.set_title(title or "TD3 test return, mean \u00b1 std over seeds")
  ax.grid(alpha=0.3)
  ax.legend(fontsize=8)
  fig.tight_layout()
  fig.savefig(path, dpi=120)
  plt.close(fig)


# ----------------------------------------------------------------------------------------------
# The run
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass
class RunResult:
  curves: Any            # pandas DataFrame (the curves.csv rows)
  state: Any             # the final RunnerState, leading axes [condition, seed]
  periods_done: int      # evaluation periods done (of td3.n_chunks)
  finished: bool
  run_dir: str


def _config_record(robot, config, seeds, env_kwargs, eval_kwargs, conditions, extra,
                   curriculum=None, representation=None):
  return {"robot": robot, "td3": config.to_dict(), "seeds": [int(s) for s in seeds],
          "env_kwargs": dict(env_kwargs or {}), "eval_kwargs": dict(eval_kwargs or {}),
          "conditions": [dict(c) for c in (conditions or [{}])],
          "curriculum": dict(curriculum or {}), "representation": representation,
          **(extra or {})}


_RECORD_KEYS = ("robot", "td3", "seeds", "env_kwargs", "eval_kwargs", "conditions",
                "curriculum", "representation")


def train_run(robot: str, config: TD3Config, seeds: Sequence[int] = (0,),
              run_dir: str | None = None, *, env_kwargs: dict | None = None,
              eval_kwargs: dict | None = None, conditions: Sequence[dict] | None = None,
              segment_evals: int = 10, resume: bool = True, max_periods: int | None = None,
              checkpoint: bool = True, checkpoint_buffer: bool = True,
              log: Callable[[str], Any] | None = print, record_extra: dict | None = None,
              curriculum: dict | None = None, representation: str | None = None,
              devices=None) -> RunResult:
  """Trains ``robot`` (an envdesign_jax robot, or ``probe:<name>``) for every seed and condition.

  seeds: the run keys are ``jax.random.PRNGKey(seed)`` (the same seeds in every condition).
  env_kwargs go to ``envdesign_jax.make``; eval_kwargs and conditions: see condition_params.
  segment_evals: evaluation periods between checkpoints / CSV / plot / progress lines.
  max_periods: stop after this many periods in this call (the run resumes later from its
  checkpoint); None runs to the end. curriculum, representation and devices (default: every
  device; the seeds are split over them): see get_program and BatchedProgram.
  Returns a RunResult.
  """
  if segment_evals < 1:
    raise ValueError(f"segment_evals must be >= 1, got {segment_evals}")
  seeds = [int(s) for s in seeds]
  if not seeds or len(set(seeds)) != len(seeds):
    raise ValueError(f"seeds must be distinct and at least one, got {seeds}")
  log = log or (lambda *_: None)
  if representation:
    representation = resolve_representation(representation)
  env, prog = get_program(robot, env_kwargs, config, curriculum, representation, devices)
  td3 = prog.td3
  conditions = [dict(c) for c in (conditions or [{}])]
  tp, ep, ap = (prog.place(t, prog.replicated)
                for t in condition_params(env, config, eval_kwargs, conditions))
  clash = set(curriculum or {}) & ({k for c in conditions for k in c} | set(env_kwargs or {}))
  if clash:
    raise ValueError(f"factor(s) {sorted(clash)} are both scheduled by the curriculum and set by "
                     "a condition or env option; the schedule would override them in training: "
                     "set each factor one way")
  n_cond, n_seed = len(conditions), len(seeds)
  # padding seeds (only when the seeds do not split evenly over the devices): extra runs with
  # keys of their own, dropped from every output and from the checkpoints
  n_pad = prog.pad_seeds(n_seed)
  keys = jnp.stack([jax.random.PRNGKey(s) for s in seeds] +
                   [jax.random.PRNGKey(max(seeds) + 1 + i) for i in range(n_pad)])
  real = lambda tree: jax.tree.map(lambda x: x[:, :n_seed], tree)
  extra_cols = {"robot": robot}
  title = f"{robot}: TD3 test return, mean \u00b1 std over seeds"

  run_dir = run_dir or os.path.join("runs", robot.replace(":", "_"))
  os.makedirs(run_dir, exist_ok=True)
  record = _config_record(robot, config, seeds, env_kwargs, eval_kwargs, conditions,
                          record_extra, curriculum_specs(curriculum), representation)
  record.update(action_repeat=td3.action_repeat, agent_steps=td3.agent_steps,
                buffer_capacity=td3.capacity, eval_max_steps=td3.eval_max_steps,
                checkpoint_buffer=checkpoint_buffer, jax_version=jax.__version__,
                device=str(prog.devices[0].device_kind), n_devices=prog.n_devices)
  cfg_path = os.path.join(run_dir, "config.json")
  ckpt_dir = os.path.join(run_dir, "checkpoints")
  if not resume and os.path.isdir(ckpt_dir) and jax.process_index() == 0:
    shutil.rmtree(ckpt_dir)
  if not resume and jax.process_count() > 1:
    from jax.experimental import multihost_utils
    multihost_utils.sync_global_devices("envdesign_jax: checkpoints cleared")
  mngr = _manager(run_dir) if checkpoint else None
  try:
    latest = mngr.latest_step() if mngr is not None else None
    if latest is not None:
      with open(cfg_path) as f:
        old = json.load(f)
      missing = {"curriculum": {}, "representation": None}     # records before these existed
      diff = [k for k in _RECORD_KEYS
              if json.loads(json.dumps(record[k])) != old.get(k, missing.get(k))]
      if diff:
        raise ValueError(f"{run_dir} holds a checkpoint of a different run (differs in "
                         f"{diff}); choose another run folder or pass resume=False "
                         "(--no-resume)")
      if not os.path.isdir(os.path.join(ckpt_dir, str(latest), "rest")):
        raise ValueError(f"the checkpoint in {run_dir} has no buffer/env state (saved with "
                         "checkpoint_buffer=False), so the run cannot resume exactly; "
                         "pass resume=False (--no-resume) to start over")
    if jax.process_index() == 0:
      with open(cfg_path, "w") as f:
        json.dump(record, f, indent=2)

    t0 = time.time()
    log(f"[{robot}] {prog.describe(n_cond, n_seed)}")
    template = prog.template(keys, tp)
    if latest is not None:
      state, meta = restore_checkpoint(mngr, latest, prog.template(keys[:n_seed], tp))
      if n_pad:     # padding runs are not saved: stand-ins copied from the first seed
        state = jax.tree.map(lambda x: jnp.concatenate([x] + [x[:, :1]] * n_pad, axis=1),
                             state)
      state = prog.place(state)
      done, rows = int(meta["periods_done"]), list(meta["rows"])
      log(f"[{robot}] resumed from {run_dir} at period {done}/{td3.n_chunks} "
          f"({done * config.eval_every} env steps)")
    compile_s = 0.0
    if latest is None or done < td3.n_chunks:
      compile_s = prog.compile(template, tp, ep, ap)
      log(f"[{robot}] training program compiled in {compile_s:.1f} s ({n_cond} condition(s) "
          f"x {n_seed} seed(s), {td3.n_chunks} evaluation periods of {td3.chunk_steps} agent "
          "steps)")
    if latest is None:
      state = prog.init(keys, tp)
      state, m0 = prog.chunk(state, -1, tp, ep, ap)
      m0 = jax.tree.map(lambda x: np.asarray(x)[None], real(fetch(m0)))
      done, rows = 0, metrics_to_rows(m0, seeds, conditions, extra_cols)

    run_t0 = seg_t0 = time.time()
    pending, seg_periods, ran = [], 0, 0
    while done < td3.n_chunks and (max_periods is None or ran < max_periods):
      state, m = prog.chunk(state, done, tp, ep, ap)
      pending.append(m)
      done, seg_periods, ran = done + 1, seg_periods + 1, ran + 1
      if not (done % segment_evals == 0 or done == td3.n_chunks or ran == max_periods):
        continue
      ms = real(fetch(pending))                       # waits for the segment to finish
      dt = time.time() - seg_t0
      stacked = {k: np.stack([m[k] for m in ms]) for k in ms[0]}
      rows = rows + metrics_to_rows(stacked, seeds, conditions, extra_cols)
      steps = seg_periods * td3.chunk_steps
      last = stacked["test_return"][-1]
      log(f"[{robot}] env steps {done * config.eval_every:>9d}/{config.total_steps} | "
          f"{steps * n_seed * n_cond / dt:9.0f} agent steps/s over {n_cond}x{n_seed} runs "
          f"({1e6 * dt / steps:7.0f} us per training step) | test return "
          f"{np.mean(last):9.1f} +- {np.std(last):7.1f} | {dt:6.1f} s")
      write_curves(run_dir, rows, title)
      if mngr is not None:
        save_checkpoint(mngr, done, real(state) if n_pad else state,
                        {"periods_done": done, "rows": rows}, with_rest=checkpoint_buffer)
      seg_t0, pending, seg_periods = time.time(), [], 0
    run_s = time.time() - run_t0
    df = write_curves(run_dir, rows, title)
    with open(os.path.join(run_dir, "timing.json") if jax.process_index() == 0 else os.devnull,
              "w") as f:
      json.dump({"wall_s_this_call": time.time() - t0, "compile_s": compile_s,
                 "periods_this_call": ran, "train_s_this_call": run_s,
                 "agent_steps_per_s_all_runs": ran * td3.chunk_steps * n_seed * n_cond /
                 max(run_s, 1e-9), "us_per_training_step": 1e6 * run_s /
                 max(ran * td3.chunk_steps, 1), "device": record["device"]}, f, indent=2)
  finally:
    if mngr is not None:
      mngr.close()
  return RunResult(curves=df, state=real(state) if n_pad else state, periods_done=done, finished=done == td3.n_chunks,
                   run_dir=run_dir)


def load_policies(run_dir: str, step: int | None = None):
  """(td3, agent [cond, seed, ...], record) from a run folder's checkpoint (latest by default)."""
  with open(os.path.join(run_dir, "config.json")) as f:
    record = json.load(f)
  config = TD3Config.from_dict(record["td3"])
  env, prog = get_program(record["robot"], record["env_kwargs"], config,
                          record.get("curriculum"), record.get("representation"))
  td3 = prog.td3
  tp, _, _ = condition_params(env, config, record["eval_kwargs"], record["conditions"])
  keys = jnp.stack([jax.random.PRNGKey(s) for s in record["seeds"]])
  template = prog.template(keys, tp)
  mngr = _manager(run_dir)
  step = mngr.latest_step() if step is None else step
  if step is None:
    raise ValueError(f"{run_dir} has no checkpoint")
  agent, meta = restore_checkpoint(mngr, step, template, agent_only=True)
  mngr.close()
  return td3, agent, record


def evaluate_run(run_dir: str, n_episodes: int = 10, seed: int = 12345, step: int | None = None,
                 **factors):
  """Tests a run's checkpointed policies on its eval condition with ``factors`` overridden
  (traced env factors). Returns a DataFrame: condition, seed, test_return, test_length."""
  import pandas as pd
  from envdesign_jax import evaluate as evaluate_lib
  td3, agent, record = load_policies(run_dir, step)
  conditions = record["conditions"]
  _, ep, _ = condition_params(td3.env, td3.config, {**record["eval_kwargs"], **factors},
                              conditions)

  def one(actor, params, key):
    return evaluate_lib.run_episodes(td3.env, params, functools.partial(td3.nets.actor, actor),
                                     key, n_episodes, td3.eval_max_steps)

  key = jax.random.PRNGKey(seed)
  f = jax.jit(jax.vmap(jax.vmap(one, in_axes=(0, None, None)), in_axes=(0, 0, None)))
  ret, length = jax.device_get(f(agent.actor, ep, key))
  rows = []
  for i, c in enumerate(conditions):
    for j, s in enumerate(record["seeds"]):
      rows.append({"condition": condition_label(c), **c, **factors, "seed": s,
                   "test_return": float(np.mean(ret[i, j])),
                   "test_return_std": float(np.std(ret[i, j])),
                   "test_length": float(np.mean(length[i, j]))})
  return pd.DataFrame(rows)

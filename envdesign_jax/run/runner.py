"""The host side of a training run: a run folder, checkpoints, resume, curves, a plot, progress.

``train_run`` trains every seed (and every condition) of a run in one vmapped program, one
jitted call per evaluation period, and after every segment of ``segment_evals`` periods writes:

    <run_dir>/config.json      what was run (TD3 config, env options, seeds, conditions, asset)
    <run_dir>/run_info.json    where and from what: commit, command line, versions, XLA flags,
                               devices; one record per call, a resumed call appends (run_info)
    <run_dir>/curves.csv       tidy: one row per condition, seed and evaluation
    <run_dir>/episodes.csv     every test episode's return and length
    <run_dir>/curves.png       test return, mean over seeds with a 95 % bootstrap band, one line
                               per condition (run.curves)
    <run_dir>/summary.csv/.md  final return, AUC and IQM with 95 % intervals (run.summary)
    <run_dir>/checkpoints/<n>  orbax (run.checkpoint): "agent", "rest" (off with
                               checkpoint_buffer=False), "meta" (JSON: evaluation periods done,
                               the metrics so far)
    <run_dir>/timing.json      compile and run wall times, steps/s, and the machine's CPU
                               shares while training (busy / idle / steal: run_info.cpu_shares)

A call on a folder with a checkpoint of the same run continues from it; on a CPU the result
equals an uninterrupted run exactly (same programs, state, keys; GPU: benchmarks/rerun_identity).
"""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import time
from collections.abc import Callable, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import multihost_utils

from envdesign_jax.policy import POLICY_DIR
from envdesign_jax.robots import env_asset
from envdesign_jax.run import run_info
from envdesign_jax.run.checkpoint import manager, restore_latest, save_checkpoint
from envdesign_jax.run.conditions import CURRICULUM_PREFIX, condition_params
from envdesign_jax.run.curves import curves_frame, metrics_to_rows, write_curves
from envdesign_jax.run.export import export_policy
from envdesign_jax.run.folder import RunFolderLock, check_identity, write_record
from envdesign_jax.run.programs import curriculum_specs, env_identity, env_label, get_program
from envdesign_jax.run.progress import eta_seconds, format_eta, report
from envdesign_jax.run.representation import resolve_representation
from envdesign_jax.run.sharding import BatchedProgram, fetch
from envdesign_jax.td3 import TD3Config


class TrainingDiverged(ValueError):
  """A run's networks became non-finite (NaN or inf): the run stops there."""


@dataclasses.dataclass
class RunResult:
  curves: Any            # pandas DataFrame (the curves.csv rows)
  state: Any             # the final RunnerState, leading axes [condition, seed]
  periods_done: int      # evaluation periods done (of td3.n_periods)
  finished: bool
  run_dir: str


@dataclasses.dataclass
class _Run:
  """What the pieces of one train_run call share: the program, the params [C] laid out for it,
  the keys [C, S + padding], the run folder, and how to log."""

  robot: str
  config: TD3Config
  prog: BatchedProgram
  seeds: list[int]
  conditions: list[dict]
  train_params: Any
  eval_params: Any
  agent_params: Any
  keys: jax.Array
  n_pad: int
  run_dir: str
  log: Callable[[str], Any]
  progress_fn: Callable[[int, dict], Any] | None = None

  @property
  def td3(self):
    return self.prog.td3

  def real(self, tree):
    """``tree`` without the padding seeds."""
    n = len(self.seeds)
    return jax.tree.map(lambda x: x[:, :n], tree)

  def rows(self, metrics) -> list[dict]:
    return metrics_to_rows(metrics, self.seeds, self.conditions, {"robot": self.robot})

  def write_curves(self, rows):
    return write_curves(self.run_dir, rows,
                        f"{self.robot}: TD3 test return, mean over seeds, 95 % bootstrap band")

  def period(self, state, period: int):
    return self.prog.period(state, period, self.train_params, self.eval_params,
                            self.agent_params)


def _check_args(segment_evals, seeds, curriculum, conditions, env_kwargs) -> list[int]:
  if segment_evals < 1:
    raise ValueError(f"segment_evals must be >= 1, got {segment_evals}")
  if isinstance(seeds, (int, str)) or not hasattr(seeds, "__iter__"):
    raise ValueError(f"seeds must be a sequence of ints (e.g. range(2)), got {seeds!r}")
  seeds = [int(s) for s in seeds]
  if not seeds or len(set(seeds)) != len(seeds):
    raise ValueError(f"seeds must be distinct and at least one, got {seeds}")
  set_here = {k.removeprefix(CURRICULUM_PREFIX) for c in conditions for k in c}
  clash = set(curriculum or {}) & (set_here | set(env_kwargs or {}))
  if clash:
    raise ValueError(f"factor(s) {sorted(clash)} are both scheduled by the curriculum and set by "
                     "a condition or env option (the schedule would override it): set each one way")
  return seeds


def program_inputs(env, config: TD3Config, seeds, env_kwargs, eval_kwargs, conditions,
                   curriculum, representation, devices, segment_evals: int = 1):
  """What train_run builds before its folder: the conditions and seeds checked, the resolved
  representation, the (shared) program, the params [C] laid out for it and the keys with the
  padding seeds. run.ahead.compile_ahead builds the same, so its compile is train_run's."""
  conditions = [dict(c) for c in (conditions or [{}])]
  seeds = _check_args(segment_evals, seeds, curriculum, conditions, env_kwargs)
  if representation:
    representation = resolve_representation(representation)
  env_obj, prog = get_program(env, env_kwargs, config, curriculum, representation, devices)
  params = tuple(prog.place(t, prog.replicated)
                 for t in condition_params(env_obj, config, eval_kwargs, conditions))
  # padding seeds (to split the seeds evenly, at least 2 per device: sharding.py): extra runs with
  # keys of their own, dropped from every output and from the checkpoints
  n_pad = prog.pad_seeds(len(seeds))
  keys = jnp.stack([jax.random.PRNGKey(s) for s in seeds] +
                   [jax.random.PRNGKey(max(seeds) + 1 + i) for i in range(n_pad)])
  return conditions, seeds, representation, env_obj, prog, params, n_pad, keys


def _record(run: _Run, env, env_kwargs, eval_kwargs, extra, curriculum, representation,
            checkpoint_buffer) -> dict:
  """config.json: what was run (folder.IDENTITY_KEYS) and how."""
  td3 = run.td3
  return {"robot": run.robot, "asset": env_asset(env), "env": env_identity(env),
          "td3": run.config.to_dict(), "seeds": run.seeds, "env_kwargs": dict(env_kwargs or {}),
          "eval_kwargs": dict(eval_kwargs or {}), "conditions": [dict(c) for c in run.conditions],
          "curriculum": curriculum_specs(curriculum), "representation": representation,
          **(extra or {}),
          "action_repeat": td3.action_repeat, "agent_steps": td3.agent_steps,
          "buffer_capacity": td3.capacity, "eval_max_steps": td3.eval_max_steps,
          "checkpoint_buffer": checkpoint_buffer, "jax_version": jax.__version__,
          "device": str(run.prog.devices[0].device_kind), "n_devices": run.prog.n_devices}


def _clear_checkpoints(run_dir: str):
  """--no-resume: one process removes the folder's checkpoints, the others wait for it."""
  ckpt_dir = os.path.join(run_dir, "checkpoints")
  if os.path.isdir(ckpt_dir) and jax.process_index() == 0:
    shutil.rmtree(ckpt_dir)
  if jax.process_count() > 1:
    multihost_utils.sync_global_devices("envdesign_jax: checkpoints cleared")


def _check_resumable(run_dir: str, latest: int):
  """Refuses a checkpoint without the buffer/env state (saved with checkpoint_buffer=False)."""
  if not os.path.isdir(os.path.join(run_dir, "checkpoints", str(latest), "rest")):
    raise ValueError(f"the checkpoint in {run_dir} has no buffer/env state (saved with "
                     "checkpoint_buffer=False), so the run cannot resume exactly; "
                     "pass resume=False (--no-resume) to start over")


def _restore(run: _Run, mngr):
  """(state [C, S + padding] laid out for the program, periods done, rows so far) from the
  newest intact checkpoint (damaged newer ones are skipped with a warning), or None if none."""
  n_seed = len(run.seeds)
  step, state, meta = restore_latest(
      mngr, run.prog.template(run.keys[:n_seed], run.train_params), warn=run.log)
  if step is None:
    return None
  if run.n_pad:          # padding runs are not saved: stand-ins copied from the first seed
    state = jax.tree.map(lambda x: jnp.concatenate([x] + [x[:, :1]] * run.n_pad, axis=1), state)
  done = int(meta["periods_done"])
  run.log(f"[{run.robot}] resumed from {run.run_dir} at period {done}/{run.td3.n_periods} "
          f"({done * run.config.eval_every} env steps)")
  return run.prog.place(state), done, list(meta["rows"])


@jax.jit
def _finite_runs(agent):
  """[C, S] whether every network weight of each run is finite."""
  ok = [jnp.all(jnp.isfinite(x), axis=tuple(range(2, x.ndim)))
        for x in jax.tree.leaves(agent) if jnp.issubdtype(x.dtype, jnp.inexact)]
  return jnp.all(jnp.stack(ok), axis=0)


def _check_finite(run: _Run, state, stacked: dict, done: int):
  """Raises TrainingDiverged naming the runs whose networks went non-finite (their test
  returns in ``stacked`` set to NaN first: a NaN policy's episodes end at once and pay 0)."""
  ok = np.asarray(run.real(fetch(_finite_runs(state.agent))))
  if ok.all():
    return
  stacked["test_return"] = np.where(ok[None], stacked["test_return"], np.nan)
  stacked["episode_returns"] = np.where(ok[None, ..., None], stacked["episode_returns"], np.nan)
  bad = [f"{run.conditions[i] or 'default'} seed {run.seeds[j]}" for i, j in zip(*np.nonzero(~ok))]
  return (f"training diverged: non-finite network weights by env step "
          f"{done * run.config.eval_every} in {len(bad)} run(s) ({'; '.join(bad[:4])}); stopped "
          "there (test return NaN in curves.csv; the last checkpoint is from before): lower the "
          "learning rates or check the env factors")


def _start(run: _Run):
  """A fresh state after the step-0 evaluation, and that evaluation's rows."""
  state = run.prog.init(run.keys, run.train_params)
  state, m0 = run.period(state, -1)
  m0 = jax.tree.map(lambda x: np.asarray(x)[None], run.real(fetch(m0)))
  report(run.progress_fn, m0)
  return state, 0, run.rows(m0)


def _log_segment(run: _Run, done: int, stacked: dict, n_periods: int, dt: float, eta: float):
  steps = n_periods * run.td3.period_steps
  n_cond, n_seed = len(run.conditions), len(run.seeds)
  last = stacked["test_return"][-1]
  run.log(f"[{run.robot}] env steps {done * run.config.eval_every:>9d}/"
          f"{run.config.total_steps} | {steps * n_seed * n_cond / dt:9.0f} agent steps/s over "
          f"{n_cond}x{n_seed} runs ({1e6 * dt / steps:7.0f} us per training step) | test return "
          f"{np.mean(last):9.1f} +- {np.std(last):7.1f} | {dt:6.1f} s | ETA {format_eta(eta)}")


def _train_periods(run: _Run, state, done: int, rows: list, segment_evals: int,
                   max_periods: int | None, mngr, checkpoint_buffer: bool,
                   deadline: float | None = None, first_seg_s: float = 0.0):
  """Runs periods until the end (or ``max_periods``, or the segment boundary after which
  another segment as long as the last would pass ``deadline``, a time.time(); before the
  first segment, one of ``first_seg_s``); after each segment fetches its metrics, logs, writes
  the curves and checkpoints. Returns (state, done, rows, periods run)."""
  n_total = run.td3.n_periods
  seg_t0 = t0 = time.time()
  pending, seg_periods, ran, seg_dt = [], 0, 0, first_seg_s
  while done < n_total and (max_periods is None or ran < max_periods):
    if deadline is not None and seg_periods == 0 and time.time() + seg_dt > deadline:
      run.log(f"[{run.robot}] stopping at period {done}/{n_total}: another segment would pass "
              "--max-minutes; rerun to resume")
      break
    state, m = run.period(state, done)
    pending.append(m)
    done, seg_periods, ran = done + 1, seg_periods + 1, ran + 1
    if not (done % segment_evals == 0 or done == n_total or ran == max_periods):
      continue
    ms = run.real(fetch(pending))                    # waits for the segment to finish
    dt = time.time() - seg_t0
    stacked = {k: np.stack([m[k] for m in ms]) for k in ms[0]}
    diverged = _check_finite(run, state, stacked, done)
    rows = rows + run.rows(stacked)
    report(run.progress_fn, stacked)
    _log_segment(run, done, stacked, seg_periods, dt,
                 eta_seconds(time.time() - t0, ran, n_total - done))
    run.write_curves(rows)
    if diverged:
      raise TrainingDiverged(diverged)
    if mngr is not None:
      save_checkpoint(mngr, done, run.real(state) if run.n_pad else state,
                      {"periods_done": done, "rows": rows}, with_rest=checkpoint_buffer)
    seg_t0, pending, seg_periods, seg_dt = time.time(), [], 0, dt
  return state, done, rows, ran


def _export(run: _Run, state, record: dict, env, done: int):
  """policy/ (run.export) from the final state; a run with a representation logs why not.
  A fresh start (nothing restored) removes an earlier call's policy/ before training."""
  try:
    export_policy(run.run_dir, run.real(fetch(state.agent.actor)), record, env,
                  done * run.config.eval_every)
  except ValueError as e:
    run.log(f"[{run.robot}] policy not exported: {e}")


def _segment_estimate(run: _Run, segment_evals: int, device) -> float:
  """Seconds a segment took in the folder's last call (its timing.json) on the same device;
  0 when there is none. A resumed call has no segment of its own yet to judge the deadline by."""
  try:
    with open(os.path.join(run.run_dir, "timing.json")) as f:
      t = json.load(f)
    if t.get("device") != device or not t.get("periods_this_call"):
      return 0.0
    return float(t["us_per_training_step"]) * 1e-6 * run.td3.period_steps * segment_evals
  except (OSError, ValueError, TypeError, KeyError):
    return 0.0


def _write_timing(run: _Run, wall_s, compile_s, ran, run_s, device, cpu_share):
  n_runs = len(run.seeds) * len(run.conditions)
  steps = ran * run.td3.period_steps
  path = os.path.join(run.run_dir, "timing.json") if jax.process_index() == 0 else os.devnull
  with open(path, "w") as f:
    json.dump({"wall_s_this_call": wall_s, "compile_s": compile_s, "periods_this_call": ran,
               "train_s_this_call": run_s,
               "agent_steps_per_s_all_runs": steps * n_runs / max(run_s, 1e-9),
               "us_per_training_step": 1e6 * run_s / max(steps, 1), "device": device,
               "machine_cpu_while_training": cpu_share}, f, indent=2)


def train_run(env, config: TD3Config, seeds: Sequence[int] = (0,),
              run_dir: str | None = None, *, env_kwargs: dict | None = None,
              eval_kwargs: dict | None = None, conditions: Sequence[dict] | None = None,
              segment_evals: int = 10, resume: bool = True, max_periods: int | None = None,
              max_minutes: float | None = None, checkpoint: bool = True,
              checkpoint_buffer: bool = True,
              log: Callable[[str], Any] | None = print, record_extra: dict | None = None,
              curriculum: dict | None = None, representation: str | None = None,
              devices=None, progress_fn: Callable[[int, dict], Any] | None = None) -> RunResult:
  """Trains ``env`` (an envdesign_jax robot name, or an Env object) for every seed and condition.

  seeds: the run keys are ``jax.random.PRNGKey(seed)`` (the same seeds in every condition).
  env_kwargs go to ``envdesign_jax.make``; eval_kwargs and conditions: see condition_params.
  segment_evals: evaluation periods between checkpoints / CSV / plot / progress lines.
  max_periods: stop after this many periods in this call (the run resumes later from its
  checkpoint); None runs to the end. max_minutes: stop at the last segment boundary that keeps
  this call (compile included) within that many minutes of wall time (a resumed call judges its
  first segment by the folder's timing.json from the last call on the same device). curriculum,
  representation and devices (default: every device; the seeds are split over them): see
  get_program and BatchedProgram. progress_fn(env_steps, metrics): called after every
  evaluation with that evaluation's metrics ([condition, seed] arrays; see run.progress).
  Returns a RunResult.
  """
  started = time.time()
  if max_minutes is not None and not max_minutes > 0:
    raise ValueError(f"max_minutes must be a number > 0, got {max_minutes!r}")
  conditions, seeds, representation, env_obj, prog, params, n_pad, keys = program_inputs(
      env, config, seeds, env_kwargs, eval_kwargs, conditions, curriculum, representation,
      devices, segment_evals)
  robot = env_label(env)
  run_dir = run_dir or os.path.join("runs", robot.replace(":", "_"))
  run = _Run(robot, config, prog, seeds, conditions, *params, keys, n_pad, run_dir,
             log or (lambda *_: None), progress_fn)
  prog.check_memory(prog.template(keys, run.train_params))    # before any folder is made
  os.makedirs(run_dir, exist_ok=True)
  record = _record(run, env, env_kwargs, eval_kwargs, record_extra, curriculum,
                   representation, checkpoint_buffer)
  lock = RunFolderLock(run_dir).acquire()          # refuses a second writer
  mngr = None
  try:
    if resume:
      check_identity(run_dir, record)                # a folder is one run, for every writer
    else:
      _clear_checkpoints(run_dir)
    mngr = manager(run_dir)          # read even with checkpoint=False: never restart silently
    latest = mngr.latest_step() if resume else None
    if latest is not None:
      _check_resumable(run_dir, latest)
    t0 = time.time()
    run.log(f"[{robot}] {prog.describe(len(conditions), len(seeds))}")
    restored = _restore(run, mngr) if latest is not None else None
    if restored is not None and restored[1] == run.td3.n_periods:
      run.log(f"[{robot}] {run_dir} holds this run finished ({restored[1]} evaluation periods, "
              f"{config.total_steps} env steps): nothing to do, nothing rewritten")
      state, done, rows = restored
      return RunResult(curves=curves_frame(rows), state=run.real(state) if n_pad else state,
                       periods_done=done, finished=True, run_dir=run_dir)
    if jax.process_index() == 0:
      if restored is None:          # a fresh start: an earlier call's policy/ is not this run's
        shutil.rmtree(os.path.join(run_dir, POLICY_DIR), ignore_errors=True)
      write_record(run_dir, record, resumed=restored is not None)
    # fresh whenever nothing was restored (--no-resume, or a folder whose earlier calls left no
    # checkpoint): training restarts at period 0, so the earlier calls' records are not this run's
    run_info.start(run_dir, started, restored[1] if restored is not None else 0,
                   fresh=restored is None, log=run.log)
    template = prog.template(keys, run.train_params)
    run.log(f"[{robot}] compiling the training program ({len(conditions)} condition(s) x "
            f"{len(seeds)} seed(s); on a CPU this takes from seconds to minutes)...")
    compile_s = prog.compile(template, run.train_params, run.eval_params, run.agent_params,
                             keys=keys if restored is None else None)   # fresh: + init, eval
    how = (f"in {compile_s:.1f} s" if compile_s else
           "already (compiled ahead, or by an earlier run in this process)")
    run.log(f"[{robot}] training program compiled {how} ({len(conditions)} "
            f"condition(s) x {len(seeds)} seed(s), {run.td3.n_periods} evaluation periods of "
            f"{run.td3.period_steps} {'env' if run.td3.held else 'agent'} steps)")
    state, done, rows = restored if restored is not None else _start(run)

    run_t0, cpu_t0 = time.time(), run_info.cpu_times()
    deadline = None if max_minutes is None else t0 + 60.0 * max_minutes
    first_seg_s = (_segment_estimate(run, segment_evals, record["device"])
                   if restored is not None and deadline is not None else 0.0)
    state, done, rows, ran = _train_periods(run, state, done, rows, segment_evals, max_periods,
                                            mngr if checkpoint else None, checkpoint_buffer,
                                            deadline, first_seg_s)
    run_s, cpu_share = time.time() - run_t0, run_info.cpu_shares(cpu_t0, run_info.cpu_times())
    df = run.write_curves(rows)
    _export(run, state, record, env_obj, done)
    if ran:          # a call that trained nothing keeps the last call's timing (its estimate)
      _write_timing(run, time.time() - t0, compile_s, ran, run_s, record["device"], cpu_share)
    run_info.finish(run_dir, done)
  finally:
    if mngr is not None:
      mngr.close()
    lock.release()
  return RunResult(curves=df, state=run.real(state) if n_pad else state, periods_done=done,
                   finished=done == run.td3.n_periods, run_dir=run_dir)

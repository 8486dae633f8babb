"""Train TD3 on a locomotion env: every seed (and condition) in one vmapped, jitted program.

    python -m envdesign_jax.train                               # small CPU run -> runs/default/
    python -m envdesign_jax.train --robot hopper --seeds 10 --steps 1000000 --full
    python -m envdesign_jax.train --robot walker2d --survival-bonus 5 --eval-survival-bonus 0
    python -m envdesign_jax.train --robot hopper --condition kappa=0 --condition kappa=0.5
    python -m envdesign_jax.train --robot hopper --curriculum kappa=step:0.3:0:180000
    python -m envdesign_jax.train --robot hopper --representation runs/hopper_full_1000k

Without ``--full`` / ``--small`` the size follows the machine: on a GPU the study's full-size
settings (10 seeds, 1M env steps, 25k random start steps, 10 test episodes every 5000 steps,
256-256 networks); on a CPU a small run that finishes within minutes (2 seeds, 20k env steps,
2k random start steps, 5 test episodes every 2000 steps, 64-64 networks). Any option given on
the command line overrides the preset. The run folder gets config.json, run_info.json (commit,
command line, versions, devices), curves.csv (episodes.csv: every test episode), curves.png (a
95 % bootstrap band over seeds), summary.md/.csv (final return, AUC, IQM with 95 % intervals),
policy/ (the trained actors, envdesign_jax.policy.load_policy), timing.json and orbax
checkpoints; running the same command again resumes from the last one.
``--log tensorboard`` adds RUN_DIR/tb, one TensorBoard series per (condition, seed).

The seeds are split over every device JAX sees (jax.sharding: a Mesh over the devices, the seed
axis partitioned, one shard_map'ed program); the first progress line says how. A seed's result
does not depend on the number of devices. Over several hosts, add ``--distributed``.
"""
from __future__ import annotations

import argparse
import dataclasses
import errno
import os
import sys

import jax
import numpy as np

from envdesign_jax.cli.options import parse_conditions, parse_pairs
from envdesign_jax.factors import EnvConfig, EnvParams
from envdesign_jax.run import curriculum_specs, train_run
from envdesign_jax.run.programs import env_label
from envdesign_jax.run.progress import TensorBoardProgress
from envdesign_jax.td3 import PRESETS, TD3Config
from envdesign_jax.td3.config import FIELDS

_FIELDS = {f.name: f for f in FIELDS}


DISK_FULL = ("; the last complete checkpoint and curves are kept: free some space and rerun the "
             "same command to resume")


def _env_fields():
  """(static EnvConfig fields, traced EnvParams fields) as dataclass Field lists."""
  static = [f for f in dataclasses.fields(EnvConfig) if f.name != "robot"]
  return static, list(dataclasses.fields(EnvParams))


def _presets(name: str) -> str:
  """``full X, small Y``: a setting's value in each preset (a TD3Config field or a Preset's)."""
  def value(p):
    v = getattr(p.config, name) if name in _FIELDS else getattr(p, name)
    return ",".join(map(str, v)) if isinstance(v, tuple) else v
  return ", ".join(f"{k} {value(p)}" for k, p in PRESETS.items())


def _add_config_flag(group, f: dataclasses.Field):
  """The flag of TD3Config field ``f``, from its metadata: preset fields default to None (the
  preset's value is used), the others to the field's default."""
  meta = f.metadata
  name = meta["flag"] or f.name
  flag, metavar = "--" + name.replace("_", "-"), name.upper()
  if meta["preset"]:
    kind = str if f.name == "hidden_sizes" else type(f.default)
    group.add_argument(flag, dest=f.name, metavar=metavar, type=kind, default=None,
                       help=f"{meta['help']} ({_presets(f.name)})")
  elif isinstance(f.default, bool):
    group.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction,
                       default=f.default, help=f"{meta['help']} (default: {f.default})")
  else:
    group.add_argument(flag, dest=f.name, metavar=metavar, default=f.default,
                       type=int if f.default is None else type(f.default),
                       help=meta["help"] + ("" if f.default is None else f" ({f.default})"))


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(
      prog="python -m envdesign_jax.train", description=__doc__,
      formatter_class=argparse.RawDescriptionHelpFormatter)
  g = p.add_argument_group("run")
  g.add_argument("--robot", default="hopper",
                 help="hopper, walker2d, halfcheetah, ant or humanoid (default: hopper)")
  size = g.add_mutually_exclusive_group()
  size.add_argument("--full", action="store_true",
                    help="the study's full-size settings (default on a GPU)")
  size.add_argument("--small", action="store_true",
                    help="the small CPU demonstration settings (default on a CPU)")
  g.add_argument("--seeds", type=int, help="number of seeds, trained together in one program "
                 f"({_presets('seeds')})")
  g.add_argument("--first-seed", type=int, default=0,
                 help="seeds are first-seed .. first-seed+seeds-1 (default 0)")
  _add_config_flag(g, _FIELDS["total_steps"])
  g.add_argument("--condition", action="append", metavar="K=V[,K=V]",
                 help="one condition trained alongside the others in the same program (repeat "
                      "the flag): traced env factors (kappa, torque_scale, ...), eval_<factor> "
                      "for the test env only, or traced agent settings (infinite_bootstrap, "
                      "expl_noise, discount, tau, actor_lr, critic_lr, policy_noise, "
                      "noise_clip)")
  g.add_argument("--curriculum", action="append", metavar="FACTOR=SCHEDULE",
                 help="schedule a traced training factor over env steps (repeat the flag for "
                      "several): FACTOR=step:START:END:AT (START before env step AT, then END) "
                      "or FACTOR=linear:START:END:T0:T1 (START until T0, straight to END at "
                      "T1); e.g. kappa=step:0.3:0:180000, torque_scale=linear:1.6:1:0:500000. "
                      "The test env is not scheduled")
  g.add_argument("--representation", metavar="RUN_DIR[:SEED]", default=None,
                 help="pre-trained representation: the trained actor of that run folder (its "
                      "first seed, or SEED), frozen and without its output layer, is the input "
                      "of the new agent's actor and critics")
  g.add_argument("--name", default=None, help="run folder name under --runs-dir "
                 "(default: 'default' for the plain small run, else built from the options)")
  g.add_argument("--runs-dir", default="runs", help="parent folder of run folders (runs)")
  g.add_argument("--run-dir", default=None, help="explicit run folder (overrides --name)")
  g.add_argument("--segment-evals", type=int,
                 help="evaluation periods between checkpoints/progress lines "
                      f"({_presets('segment_evals')})")
  g.add_argument("--max-periods", type=int, default=None,
                 help="stop after this many evaluation periods (resume later by rerunning)")
  g.add_argument("--max-minutes", type=float, default=None,
                 help="stop at the last segment boundary that keeps this call within this many "
                      "minutes of wall time, compile included (for a lent machine; resume "
                      "later by rerunning)")
  g.add_argument("--log", choices=("none", "tensorboard"), default="none",
                 help="live logs besides the terminal: 'tensorboard' writes RUN_DIR/tb/<condition>/"
                      "seed<seed> event files, one series per (condition, seed) (view with "
                      "tensorboard --logdir RUN_DIR/tb; needs the 'logs' extra)")
  g.add_argument("--no-resume", action="store_true",
                 help="start over even if the run folder holds a checkpoint of this run")
  g.add_argument("--no-checkpoint", action="store_true", help="write no checkpoints")
  g.add_argument("--no-checkpoint-buffer", action="store_true",
                 help="checkpoint only the agent (networks, targets, Adam states), not the "
                      "replay buffer/env states: smaller, but the run cannot resume")
  g.add_argument("--distributed", action="store_true",
                 help="a sweep over several hosts: call jax.distributed.initialize() first (the "
                      "coordinator, process count and id come from the cluster environment, e.g. "
                      "SLURM, or JAX_COORDINATOR_ADDRESS / JAX_NUM_PROCESSES / JAX_PROCESS_ID); "
                      "run the same command on every host. On one host nothing is needed: the "
                      "seeds are always split over every local device")
  g.add_argument("--jax-cache", default=os.environ.get(
      "JAX_COMPILATION_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache",
                                                "envdesign_jax", "xla")),
                 help="persistent XLA compilation cache (a rerun skips most of the compile); "
                      "'' to disable")

  g = p.add_argument_group("agent (TD3; defaults are the study's)")
  for f in FIELDS:
    if f.name == "actor_lr":
      g.add_argument("--lr", type=float, default=None, help="Adam learning rate of both actor "
                     "and critics (sets --actor-lr and --critic-lr)")
    if f.metadata["flag"] is not None and f.name != "total_steps":
      _add_config_flag(g, f)

  static, traced = _env_fields()
  g = p.add_argument_group("env, static options (a change recompiles)")
  for f in static:
    flag = "--" + f.name.replace("_", "-")
    if isinstance(f.default, bool):
      g.add_argument(flag, action=argparse.BooleanOptionalAction, default=None,
                     help=f"(default {f.default})")
    else:
      g.add_argument(flag, type=type(f.default), default=None, help=f"(default {f.default})")
  g = p.add_argument_group("env, traced factors (training env; see envdesign_jax.factors)")
  for f in traced:
    g.add_argument("--" + f.name.replace("_", "-"), type=float, default=None,
                   help=f"(default: the robot's own, {f.default} for most)")
  g = p.add_argument_group("test env (the evaluations; default: the training values)")
  for f in traced:
    g.add_argument("--eval-" + f.name.replace("_", "-"), type=float, default=None,
                   dest="eval_" + f.name, help=f"test value of {f.name}")
  g.add_argument("--env-option", action="append", metavar="K=V",
                 help="any other option for envdesign_jax.make")
  return p


def _config(p, a, preset) -> TD3Config:
  """TD3Config from the flags; a preset field not given on the command line takes the preset's
  value; --lr sets both learning rates."""
  values = {}
  for f in FIELDS:
    if f.metadata["flag"] is None:
      continue
    v = getattr(a, f.name)
    if v is None and f.metadata["preset"]:
      v = getattr(preset.config, f.name)
    if f.name == "hidden_sizes" and isinstance(v, str):
      try:
        v = tuple(int(h) for h in v.split(",") if h.strip())
      except ValueError:
        p.error(f"--hidden takes comma-separated layer sizes (positive ints, e.g. 64,64), "
                f"got {v!r}")
    values[f.name] = v
  if a.lr is not None:
    values["actor_lr"] = values["critic_lr"] = a.lr
  try:
    return TD3Config(**values)
  except ValueError as e:
    p.error(str(e))


def _run_name(a, argv, robot, preset_name, config, env_kwargs, eval_kwargs, curriculum,
              conditions) -> str:
  plain = (argv if argv is not None else sys.argv[1:]) in ([], ["--small"])
  return a.name or ("default" if plain else "_".join(
      [robot.replace(":", "-"), preset_name, f"{config.total_steps // 1000}k"] +
      [f"{k}{v}" for k, v in sorted({**env_kwargs, **{"eval_" + k: v for k, v in
                                                       eval_kwargs.items()}}.items())] +
      (["ib"] if config.infinite_bootstrap else []) +
      [f"cur-{k}" for k in sorted(curriculum)] + (["repr"] if a.representation else []) +
      ([f"{len(conditions)}cond"] if conditions else [])))


def main(argv=None, env=None) -> int:
  """The train command line; ``env``: an Env object to train instead of ``--robot`` (tests pass
  a toy env; the env flags then do not apply)."""
  p = build_parser()
  a = p.parse_args(argv)
  if a.distributed:
    jax.distributed.initialize()
  if a.jax_cache:
    jax.config.update("jax_compilation_cache_dir", a.jax_cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 2.0)

  backend = jax.default_backend()
  preset_name = "full" if a.full else "small" if a.small else (
      "full" if backend in ("gpu", "cuda", "rocm", "tpu") else "small")
  preset = PRESETS[preset_name]

  static, traced = _env_fields()
  env_kwargs, eval_kwargs = {}, {}
  if env is None:
    for f in static + traced:
      v = getattr(a, f.name)
      if v is not None:
        env_kwargs[f.name] = v
    for f in traced:
      v = getattr(a, "eval_" + f.name)
      if v is not None:
        eval_kwargs[f.name] = v
  env_kwargs.update(parse_pairs(a.env_option, "--env-option"))
  conditions = parse_conditions(p, a, env_kwargs, eval_kwargs, check_env=env is None)
  curriculum = {}
  for item in a.curriculum or []:
    if "=" not in item:
      p.error(f"--curriculum: expected FACTOR=SCHEDULE, got {item!r}")
    k, v = item.split("=", 1)
    curriculum[k.strip().replace("-", "_")] = v.strip()
  try:
    curriculum = curriculum_specs(curriculum)
  except ValueError as e:
    p.error(f"--curriculum: {e}")

  config = _config(p, a, preset)
  n_seeds = a.seeds if a.seeds is not None else preset.seeds
  if n_seeds < 1:
    p.error(f"--seeds must be >= 1, got {n_seeds}")
  seeds = list(range(a.first_seed, a.first_seed + n_seeds))
  robot = a.robot if env is None else env_label(env)
  run_dir = a.run_dir or os.path.join(a.runs_dir, _run_name(
      a, argv, robot, preset_name, config, env_kwargs, eval_kwargs, curriculum, conditions))

  dev = jax.devices()[0]
  print(f"envdesign_jax.train: {robot}, {len(seeds)} seed(s) x {max(1, len(conditions))} "
        f"condition(s), {config.total_steps} env steps, preset '{preset_name}' on "
        f"{dev.platform}:{dev.device_kind} -> {run_dir}", flush=True)
  segment_evals = a.segment_evals if a.segment_evals is not None else preset.segment_evals
  tb = None
  try:
    if a.log == "tensorboard" and jax.process_index() == 0:
      tb = TensorBoardProgress(os.path.join(run_dir, "tb"), conditions, seeds)
    result = train_run(
        a.robot if env is None else env, config, seeds, run_dir, env_kwargs=env_kwargs,
        eval_kwargs=eval_kwargs, conditions=conditions or None, segment_evals=segment_evals,
        resume=not a.no_resume, max_periods=a.max_periods, max_minutes=a.max_minutes,
        checkpoint=not a.no_checkpoint,
        checkpoint_buffer=not a.no_checkpoint_buffer,
        log=lambda s: print(s, flush=True), record_extra={"preset": preset_name},
        curriculum=curriculum or None, representation=a.representation, progress_fn=tb)
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  except OSError as e:                   # the run folder: not writable, a file, a full disk
    full = e.errno in (errno.ENOSPC, errno.EDQUOT)
    print(f"error: run folder {run_dir}: {e.strerror or e}"
          f"{f' ({e.filename})' if e.filename else ''}{DISK_FULL if full else ''}",
          file=sys.stderr)
    return 2
  except KeyboardInterrupt:
    print(f"interrupted: {run_dir} keeps its last checkpoint; rerun the same command to resume",
          file=sys.stderr)
    return 130
  finally:
    if tb is not None:
      tb.close()
  df = result.curves
  last = df[df.env_steps == df.env_steps.max()]
  for cond, g in last.groupby("condition", sort=False):
    r = g.test_return.to_numpy()
    print(f"final test return [{cond}] at {int(df.env_steps.max())} env steps: "
          f"{np.mean(r):.1f} +- {np.std(r):.1f} over {len(r)} seeds")
  state = "finished" if result.finished else f"stopped at period {result.periods_done}"
  print(f"{state}; curves: {os.path.join(run_dir, 'curves.csv')}, plot: "
        f"{os.path.join(run_dir, 'curves.png')}, table: {os.path.join(run_dir, 'summary.md')}, "
        f"policy: {os.path.join(run_dir, 'policy')}")
  return 0


if __name__ == "__main__":
  sys.exit(main())

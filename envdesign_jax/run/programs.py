"""The programs of runs: an env by robot name, and one BatchedProgram per (env, env options,
config, curriculum, representation, devices), shared within the process so that repeated runs
(resumes, tests, notebooks) compile once; the policies of a saved run.

The cache and ``load_policies`` live together because a representation is built from a saved
run's policies, whose program comes from the same cache.
"""
from __future__ import annotations

import dataclasses
import json
import os

import jax
import jax.numpy as jnp
import numpy as np

import envdesign_jax.env as env_lib
from envdesign_jax import curriculum as curriculum_lib
from envdesign_jax.factors import EnvConfig, EnvParams
from envdesign_jax.robots import other_asset
from envdesign_jax.run.checkpoint import manager, restore_checkpoint, restore_latest, verify
from envdesign_jax.run.conditions import condition_params
from envdesign_jax.run.folder import env_diff, norm
from envdesign_jax.run.representation import relocate, resolve_representation, split_resolved
from envdesign_jax.run.sharding import BatchedProgram
from envdesign_jax.td3 import TD3, TD3Config, frozen_representation

_PROGRAMS: dict = {}


def make_env(robot: str, env_kwargs: dict | None = None):
  """``envdesign_jax.make(robot, **env_kwargs)``."""
  return env_lib.make(robot, **dict(env_kwargs or {}))


def env_label(env) -> str:
  """A run's robot: the robot name, or for an env object its class name."""
  return env if isinstance(env, str) else type(env).__name__


def env_identity(env) -> dict | None:
  """config.json's "env": what an envdesign_jax env object was made with, so that a run of an
  env object is told apart from one of another as a run by robot name is by its env_kwargs:
  its EnvConfig, and the EnvParams the program starts from (``default_params``), each to the
  shortest text that reads back as the same float32. Through a wrapper (brax's pass the
  attributes on) also "outer": the wrapper's class and the episode_length and action_repeat
  that TD3 reads off it, which a wrapper may set otherwise. None for a robot name (the name and
  env_kwargs say it) and for an env object of another kind (a toy, a user's: not known here)."""
  config, params = getattr(env, "config", None), getattr(env, "default_params", None)
  if isinstance(env, str) or not (isinstance(config, EnvConfig)
                                  and isinstance(params, EnvParams)):
    return None
  def f32(v):
    return np.vectorize(lambda x: float(str(np.float32(x))), otypes=[float])(v).tolist()
  out = {"config": dataclasses.asdict(config),
         "params": {f.name: f32(getattr(params, f.name)) for f in dataclasses.fields(params)}}
  if not isinstance(env, env_lib.LocomotionEnv):
    out["outer"] = {"class": type(env).__name__, "episode_length": int(env.episode_length),
                    "action_repeat": int(env.action_repeat)}
  return out


def check_env(run_dir: str, record: dict, env) -> None:
  """Refuses ``env`` (an env object given for the run of ``record``, its config.json) when the
  run recorded another (its "env", env_identity), naming the fields; passes when either is not
  known (no env given, a record from before "env", a toy)."""
  mine, theirs = env_identity(env), record.get("env")
  if mine is not None and theirs is not None and norm(mine) != norm(theirs):
    raise ValueError(f"{run_dir} trained on an env object made otherwise "
                     f"({env_diff(theirs, mine)}); pass the env it trained on, and test "
                     "factors as keyword arguments")


def curriculum_specs(curriculum: dict | None) -> dict:
  """{factor: schedule text} from {factor: Schedule or its text}; checks every schedule."""
  out = {}
  for k, v in (curriculum or {}).items():
    schedule = v if isinstance(v, curriculum_lib.Schedule) else curriculum_lib.parse(v)
    curriculum_lib.check({k: schedule})
    out[k] = curriculum_lib.spec(schedule)
  return out


def get_program(env, env_kwargs: dict | None, config: TD3Config,
                curriculum: dict | None = None, representation: str | None = None,
                devices=None):
  """(env, BatchedProgram) for a run, shared within the process.

  env: a robot name (``envdesign_jax.make(env, **env_kwargs)``) or an Env object (env_kwargs
  then empty; the same object gives the same program).
  curriculum: {traced factor: Schedule or its text (curriculum.parse)} over env steps.
  representation: ``RUN_DIR[:SEED][@STEP]`` of a trained run: that run's actor (condition 0,
  the given seed or its first, at checkpoint STEP or its latest), frozen and without its output
  layer, becomes the input of the new agent (td3.frozen_representation); an Env object is
  taken to be the env that run trained on too.
  devices: the devices the seeds are spread over (default: all, see BatchedProgram).
  """
  if not isinstance(env, str) and env_kwargs:
    raise ValueError(f"env options {sorted(env_kwargs)} apply to a robot name, not to an env "
                     "object")
  devices = list(jax.devices() if devices is None else devices)
  representation = resolve_representation(representation) if representation else None
  specs = curriculum_specs(curriculum)
  key = (env, json.dumps(env_kwargs or {}, sort_keys=True), config,
         json.dumps(specs, sort_keys=True), representation, tuple(d.id for d in devices))
  if key not in _PROGRAMS:
    env_obj = make_env(env, env_kwargs) if isinstance(env, str) else env
    phi = (pretrained_representation(representation, None if isinstance(env, str) else env,
                                     for_env=env_obj, for_config=config, label=env_label(env))
           if representation else None)
    cur = {k: curriculum_lib.parse(v) for k, v in specs.items()} or None
    if cur:
      curriculum_lib.apply(env_obj.default_params, cur, 0)     # names an unknown factor
    _PROGRAMS[key] = (env_obj, BatchedProgram(TD3(config, env_obj, representation=phi,
                                                  curriculum=cur), devices))
  return _PROGRAMS[key]


def pretrained_representation(canonical: str, env=None, for_env=None, for_config=None,
                              label=None):
  """The frozen representation phi(obs) of ``ABS_RUN_DIR:SEED@STEP`` (resolve_representation's
  form); ``env``: the Env object that run trained on, if it was not a robot name. With
  ``for_env`` / ``for_config`` / ``label`` (the new run's env object, TD3Config and robot), a
  source that cannot feed that run is refused in one line: another robot, another observation
  size (other observation factors), an actor with inputs of its own (phase, representation).
  The new agent's hidden sizes are its own: its first layer reads phi's features."""
  run_dir, seed, step = split_resolved(canonical)
  if label is not None:
    with open(os.path.join(run_dir, "config.json")) as f:
      src = json.load(f)
    if src["robot"] != label:
      raise ValueError(f"representation {canonical}: that run trained {src['robot']}, this run "
                       f"trains {label}; use a run of the same robot")
    if why := other_asset(label, src):
      raise ValueError(f"representation {canonical}: that run trained on {why}; use a run of "
                       "today's physics")
  td3, agent, record = load_policies(run_dir, step, env)
  if td3.nets.extra_dims or td3.nets.representation is not None:
    raise ValueError(f"representation {canonical}: that run's actor reads "
                     f"{'phase inputs' if td3.nets.extra_dims else 'a representation'} of its "
                     "own; use a run trained on the plain observation")
  if for_env is not None:
    need = for_env.observation_size - (for_config.extra_dims if for_config else 0)
    if td3.nets.obs_size != need:
      raise ValueError(f"representation {canonical}: that run's actor reads "
                       f"{td3.nets.obs_size}-d observations (env options "
                       f"{record['env_kwargs'] or 'none'}), this run's are {need}-d; use the "
                       "same observation options as that run")
  seeds = list(record["seeds"])
  actor = jax.tree.map(lambda x: np.asarray(x)[0, seeds.index(seed)], agent.actor)
  return frozen_representation(td3.nets, actor)


def load_policies(run_dir: str, step: int | None = None, env=None):
  """(td3, agent [cond, seed, ...], record) from a run folder's checkpoint (latest by default).
  ``env``: the Env object the run trained on when it was not a robot name. A pre-trained
  representation's source folder is found again beside ``run_dir`` if it was moved with it
  (run.representation.relocate)."""
  with open(os.path.join(run_dir, "config.json")) as f:
    record = json.load(f)
  check_env(run_dir, record, env)
  config = TD3Config.from_dict(record["td3"])
  rep = record.get("representation")
  env, prog = get_program(record["robot"] if env is None else env,
                          record["env_kwargs"] if env is None else None, config,
                          record.get("curriculum"), rep and relocate(rep, run_dir))
  td3 = prog.td3
  train_params, _, _ = condition_params(env, config, record["eval_kwargs"], record["conditions"])
  keys = jnp.stack([jax.random.PRNGKey(s) for s in record["seeds"]])
  template = prog.template(keys, train_params)
  mngr = manager(run_dir)
  try:
    if step is None:            # the newest intact one (a warning for each damaged one skipped)
      step, agent, _ = restore_latest(mngr, template, agent_only=True, delete_damaged=False)
      if step is None:
        raise ValueError(f"{run_dir} has no checkpoint")
    else:
      if step not in mngr.all_steps():
        raise ValueError(f"{run_dir} has no checkpoint {step} (it has {mngr.all_steps()})")
      why = verify(mngr, step)
      if why:
        raise ValueError(f"checkpoint {step} in {run_dir} is damaged: {why}")
      agent, _ = restore_checkpoint(mngr, step, template, agent_only=True)
  finally:
    mngr.close()
  return td3, agent, record

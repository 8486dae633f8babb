"""A trained actor on its own: ``<run_dir>/policy/`` (written at the end of every train run by
envdesign_jax.run.export) holds ``actor.npz`` (the actor's weights by name, e.g.
``params/Dense_0/kernel``, stacked [condition, seed, ...]) and ``policy.json`` (the robot, env
options, each condition's test-env factors, the network's shape, the observation and action
layouts, the run's config). ``load_policy`` turns them into an action function without the
training program::

    act, info = envdesign_jax.policy.load_policy("runs/hopper", seed=1)
    env, params = envdesign_jax.policy.policy_env(info)
    action = act(state.obs)                      # [action_size] in [-1, 1]
"""
from __future__ import annotations

import json
import os
import warnings

import jax
import jax.numpy as jnp
import numpy as np

import envdesign_jax.env as env_lib
from envdesign_jax.factors import with_values
from envdesign_jax.robots import other_asset
from envdesign_jax.td3.networks import Networks

FORMAT = "envdesign_jax.policy/1"
POLICY_DIR = "policy"
BASE_NAMES = ("z_rel", "sin_angle_to_target", "cos_angle_to_target", "0.3*vx", "0.3*vy",
              "0.3*vz", "roll", "pitch")


def observation_layout(env) -> list[str]:
  """The name of every observation entry of ``env``, in order: the originals' calc_state (the
  eight base entries, then per actuated joint its scaled position and 0.1 x speed), the feet
  contact flags (config.contacts), the joints' positions relative to the torso
  (config.joint_positions), the phase (config.phase); ``obs[i]`` for an env that is not a
  locomotion env."""
  if not hasattr(env, "spec") or not hasattr(env, "model"):
    return [f"obs[{i}]" for i in range(env.observation_size)]
  mj = env.model.mj
  joints = [mj.joint(int(j)).name for j in env.model.act_jnt]
  names = list(BASE_NAMES) + [f"{j}.{k}" for j in joints for k in ("pos", "speed")]
  if env.config.contacts:
    names += [f"contact.{f}" for f in env.spec.feet]
  if env.config.joint_positions:
    names += [f"{j}.{k}_rel_torso" for j in joints for k in "xyz"]
  if env.config.phase:
    names += ["phase.sin", "phase.cos"]
  if len(names) != env.observation_size:
    raise ValueError(f"observation layout of {len(names)} names for an observation of "
                     f"{env.observation_size}")
  return names


def action_layout(env) -> list[str]:
  """The actuated joint of each action entry (``act[i]`` for a non-locomotion env)."""
  if not hasattr(env, "model"):
    return [f"act[{i}]" for i in range(env.action_size)]
  return [env.model.mj.joint(int(j)).name for j in env.model.act_jnt]


def flatten_params(tree, prefix: str = "") -> dict:
  """{"params/Dense_0/kernel": array, ...} of a nested dict of arrays."""
  out = {}
  for k, v in tree.items():
    name = f"{prefix}{k}"
    out.update(flatten_params(v, name + "/") if isinstance(v, dict) else {name: np.asarray(v)})
  return out


def unflatten_params(flat: dict) -> dict:
  tree: dict = {}
  for name, v in flat.items():
    node = tree
    *path, leaf = name.split("/")
    for p in path:
      node = node.setdefault(p, {})
    node[leaf] = v
  return tree


def _policy_dir(path: str) -> str:
  if os.path.isfile(os.path.join(path, POLICY_DIR, "policy.json")):
    return os.path.join(path, POLICY_DIR)
  if os.path.isfile(os.path.join(path, "policy.json")):
    return path
  raise ValueError(f"{path}: no exported policy (policy/policy.json); a train run writes one at "
                   "its end (python -m envdesign_jax.run.export RUN_DIR writes one from the "
                   "latest checkpoint)")


def _index(info: dict, condition, seed) -> tuple[int, int]:
  labels = [c["label"] for c in info["conditions"]]
  if isinstance(condition, str):
    if condition not in labels:
      raise ValueError(f"condition {condition!r}: the policy has {labels}")
    i = labels.index(condition)
  else:
    i = int(condition)
    if not 0 <= i < len(labels):
      raise ValueError(f"condition {condition}: the policy has {len(labels)} ({labels})")
  seeds = list(info["seeds"])
  if seed is None:
    return i, 0
  if int(seed) not in seeds:
    raise ValueError(f"seed {seed}: the policy has seeds {seeds}")
  return i, seeds.index(int(seed))


def load_policies(path: str):
  """(networks, actor params stacked [condition, seed, ...], info) of an exported policy."""
  d = _policy_dir(path)
  with open(os.path.join(d, "policy.json")) as f:
    info = json.load(f)
  if info.get("format") != FORMAT:
    raise ValueError(f"{d}: policy format {info.get('format')!r}, expected {FORMAT!r}")
  net = info["network"]
  nets = Networks(info["obs_size"], info["action_size"], tuple(net["hidden_sizes"]),
                  net["extra_dims"])
  with np.load(os.path.join(d, "actor.npz")) as z:
    params = unflatten_params({k: jnp.asarray(z[k]) for k in z.files})
  return nets, params, info


def load_policy(path: str, condition: int | str = 0, seed: int | None = None):
  """(act, info): ``act(obs [..., obs_size]) -> action [..., action_size]`` (jitted, in
  [-1, 1]) of one trained seed (default: the first) of one condition (index or label; default
  the first) of the run folder (or policy folder) ``path``; ``info``: policy.json with
  ``condition_index``, ``seed`` and ``eval_factors`` (that condition's test-env factors) set."""
  nets, params, info = load_policies(path)
  i, j = _index(info, condition, seed)
  actor = jax.tree.map(lambda x: x[i, j], params)
  info = {**info, "condition_index": i, "seed": info["seeds"][j],
          "eval_factors": info["conditions"][i]["eval_factors"],
          "action_repeat": info["conditions"][i].get("action_repeat")}
  return jax.jit(lambda obs: nets.actor(actor, obs)), info


def policy_env(info: dict, **factors):
  """(env, params) the policy was tested on: ``envdesign_jax.make(robot, **env_kwargs)`` and its
  params with the condition's test-env factors (``factors`` overriding them); the env holds
  each action for the condition's action_repeat (a run of a held program acted every
  ``repeat`` env steps on an env of action_repeat 1)."""
  kwargs = dict(info["env_kwargs"])
  if why := other_asset(info["robot"], info.get("run_config")):
    warnings.warn(f"this policy was trained on {why}: it is replayed on today's physics",
                  stacklevel=2)
  if info.get("action_repeat") and info["action_repeat"] != kwargs.get("action_repeat", 1):
    kwargs["action_repeat"] = int(info["action_repeat"])
  env = env_lib.make(info["robot"], **kwargs)
  return env, with_values(env.default_params, **{**info["eval_factors"], **factors})

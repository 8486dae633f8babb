"""Orbax checkpoints of a runner state: "agent" (actor/critic params, targets, Adam states),
"rest" (replay buffer, env states, keys, counters: what an exact resume needs), "meta" (JSON).

Leaves are saved by position; PRNG keys as raw data; empty arrays (orbax refuses them, MJX data
has some) are left out and rebuilt from the template, so a round trip is exact.
"""
from __future__ import annotations

import math
import os

import jax
import jax.numpy as jnp
import orbax.checkpoint as ocp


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


def manager(run_dir: str, max_to_keep: int = 2):
  """The orbax CheckpointManager of ``<run_dir>/checkpoints`` (close it after use)."""
  return ocp.CheckpointManager(os.path.abspath(os.path.join(run_dir, "checkpoints")),
                               item_names=("agent", "rest", "meta"),
                               options=ocp.CheckpointManagerOptions(max_to_keep=max_to_keep))


def save_checkpoint(mngr, step: int, state, meta: dict, with_rest: bool = True):
  """Saves the agent (and, with ``with_rest``, the rest of the runner state) at ``step``."""
  items = {"agent": ocp.args.StandardSave(_to_saveable(state.agent)),
           "meta": ocp.args.JsonSave(meta)}
  if with_rest:
    items["rest"] = ocp.args.StandardSave(_to_saveable(state.replace(agent=None)))
  mngr.save(step, args=ocp.args.Composite(**items))
  mngr.wait_until_finished()


def restore_checkpoint(mngr, step: int, template, agent_only: bool = False):
  """(state or agent, meta) at ``step``; ``template`` gives the structure (arrays or shapes)."""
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

"""Orbax checkpoints of a runner state: "agent" (actor/critic params, targets, Adam states),
"rest" (replay buffer, env states, keys, counters: what an exact resume needs), "meta" (JSON).

Leaves are saved by position; PRNG keys as raw data; empty arrays (orbax refuses them, MJX data
has some) are left out and rebuilt from the template, so a round trip is exact.

Each step folder gets a ``manifest.json`` (the sha256 of every file in it), written last: a
checkpoint is intact when the manifest is there and every file matches it. ``restore_latest``
restores the newest intact checkpoint (a one-line warning for each damaged one skipped, which is
deleted so that the run can save that step again) and raises a clear error when none is intact.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import os

import jax
import jax.numpy as jnp
import orbax.checkpoint as ocp
from jax.experimental import multihost_utils

MANIFEST = "manifest.json"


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
  with _quiet_orbax():
    mngr.save(step, args=ocp.args.Composite(**items))
    mngr.wait_until_finished()
  if jax.process_index() == 0:
    folder = step_dir(mngr, step)
    tmp = os.path.join(folder, MANIFEST + ".tmp")
    with open(tmp, "w") as f:
      json.dump({"files": _hashes(folder)}, f, indent=0, sort_keys=True)
      f.flush()
      os.fsync(f.fileno())
    os.replace(tmp, os.path.join(folder, MANIFEST))
  if jax.process_count() > 1:
    multihost_utils.sync_global_devices(f"envdesign_jax: checkpoint {step} manifest")


@contextlib.contextmanager
def _quiet_orbax():
  """orbax logs a failed save's traceback (about 130 lines, from its save threads) before it
  raises the error; the error is raised all the same and the caller reports it (a full disk:
  one line from the CLI), so orbax's logger is held to CRITICAL while saving."""
  log = logging.getLogger("absl")
  level = log.level
  log.setLevel(logging.CRITICAL)
  try:
    yield
  finally:
    log.setLevel(level)


def step_dir(mngr, step: int) -> str:
  """The folder of checkpoint ``step``."""
  return os.path.join(str(mngr.directory), str(step))


def _hashes(folder: str) -> dict:
  """{relative path: sha256} of every file under ``folder`` but the manifest."""
  out = {}
  for root, _, files in os.walk(folder):
    for name in files:
      path = os.path.join(root, name)
      rel = os.path.relpath(path, folder)
      if rel in (MANIFEST, MANIFEST + ".tmp"):
        continue
      h = hashlib.sha256()
      with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
          h.update(block)
      out[rel] = h.hexdigest()
  return out


def verify(mngr, step: int) -> str | None:
  """None when checkpoint ``step`` is intact (every file as its manifest says), else why not."""
  folder = step_dir(mngr, step)
  try:
    with open(os.path.join(folder, MANIFEST)) as f:
      want = json.load(f)["files"]
  except FileNotFoundError:
    return "no manifest (the save did not finish)"
  except (OSError, ValueError, KeyError, TypeError) as e:
    return f"unreadable manifest ({type(e).__name__})"
  have = _hashes(folder)
  missing, extra = sorted(set(want) - set(have)), sorted(set(have) - set(want))
  changed = sorted(k for k in set(want) & set(have) if want[k] != have[k])
  if missing or changed or extra:
    what = [f"{len(x)} {w}" for x, w in ((missing, "missing"), (changed, "changed"),
                                          (extra, "unexpected")) if x]
    first = (missing + changed + extra)[0]
    return f"{', '.join(what)} file(s), e.g. {first}"
  return None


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


def restore_latest(mngr, template, agent_only: bool = False, warn=print, delete_damaged=True):
  """(step, state or agent, meta) of the newest intact checkpoint, or (None, None, None) when
  there is none at all. Each damaged newer one is reported in one line through ``warn`` and
  (``delete_damaged``) deleted; a ValueError says so when no checkpoint is intact."""
  steps = sorted(mngr.all_steps(), reverse=True)
  damaged = []
  for step in steps:
    why = verify(mngr, step)
    if why is None:
      try:
        state, meta = restore_checkpoint(mngr, step, template, agent_only=agent_only)
      except Exception as e:       # noqa: BLE001 -- orbax raises many kinds on a bad file
        first = (str(e).splitlines() or [""])[0][:120]
        why = f"restore failed: {type(e).__name__}: {first}"
    if why is None:
      if damaged:
        warn(f"warning: {len(damaged)} damaged checkpoint(s) in {mngr.directory} skipped "
             f"({'; '.join(f'step {s}: {w}' for s, w in damaged)}); restored step {step}")
      if delete_damaged and damaged and jax.process_index() == 0:
        for s, _ in damaged:
          mngr.delete(s)
        mngr.reload()
      return step, state, meta
    damaged.append((step, why))
  if damaged:
    raise ValueError(f"no intact checkpoint in {mngr.directory}: "
                     f"{'; '.join(f'step {s}: {w}' for s, w in damaged)}; start over with "
                     "--no-resume (resume=False) or choose another run folder")
  return None, None, None

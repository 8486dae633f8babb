"""Orbax checkpoints of a runner state round-trip exactly (keys, empty leaves included)."""
from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import pytest

from envdesign_jax import run
from envdesign_jax.run import checkpoint
from tests.helpers.runs import POINT_MASS, RUN_CFG, RUN_KW, tree_equal


def test_checkpoint_round_trip_is_exact(tmp_path):
  env, prog = run.get_program(POINT_MASS, None, RUN_CFG)
  train_params, _, _ = run.condition_params(env, RUN_CFG, None, RUN_KW["conditions"])
  keys = jnp.stack([jax.random.PRNGKey(s) for s in RUN_KW["seeds"]])
  state = prog.init(keys, train_params)
  state = state.replace(agent=state.agent.replace(
      actor=jax.tree.map(lambda x: x + 0.123, state.agent.actor)))
  mngr = checkpoint.manager(str(tmp_path))
  checkpoint.save_checkpoint(mngr, 7, state, {"periods_done": 7, "rows": []})
  restored, meta = checkpoint.restore_checkpoint(mngr, 7, jax.eval_shape(lambda: state))
  assert meta["periods_done"] == 7
  assert jax.tree.structure(restored) == jax.tree.structure(state)
  assert tree_equal(restored, state)
  agent, _ = checkpoint.restore_checkpoint(mngr, 7, state, agent_only=True)
  assert tree_equal(agent, state.agent)
  mngr.close()


def _saved_pair(tmp_path):
  """A manager holding checkpoints 1 and 2 of a point-mass state (2 different agents)."""
  env, prog = run.get_program(POINT_MASS, None, RUN_CFG)
  train_params, _, _ = run.condition_params(env, RUN_CFG, None, RUN_KW["conditions"])
  state = prog.init(jnp.stack([jax.random.PRNGKey(s) for s in RUN_KW["seeds"]]), train_params)
  mngr = checkpoint.manager(str(tmp_path))
  states = {}
  for step in (1, 2):
    states[step] = state.replace(agent=state.agent.replace(
        actor=jax.tree.map(lambda x, k=step: x + 0.1 * k, state.agent.actor)))
    checkpoint.save_checkpoint(mngr, step, states[step], {"periods_done": step, "rows": []})
  return mngr, states


def _files(folder):
  return sorted(os.path.join(r, f) for r, _, fs in os.walk(folder) for f in fs
                if f != checkpoint.MANIFEST)


def test_every_single_byte_corruption_is_detected(tmp_path):
  mngr, _ = _saved_pair(tmp_path)
  assert checkpoint.verify(mngr, 2) is None and checkpoint.verify(mngr, 1) is None
  files = _files(checkpoint.step_dir(mngr, 2))
  assert len(files) >= 5
  for path in files:
    data = bytearray(open(path, "rb").read())
    for pos in sorted({0, len(data) // 2, len(data) - 1}):
      if not data:
        continue
      data[pos] ^= 0x40
      open(path, "wb").write(bytes(data))
      assert checkpoint.verify(mngr, 2) is not None, (path, pos)
      data[pos] ^= 0x40
      open(path, "wb").write(bytes(data))
  assert checkpoint.verify(mngr, 2) is None
  mngr.close()


def test_a_damaged_latest_checkpoint_falls_back_to_the_intact_one(tmp_path):
  mngr, states = _saved_pair(tmp_path)
  big = max(_files(checkpoint.step_dir(mngr, 2)), key=os.path.getsize)
  with open(big, "r+b") as f:
    f.truncate(os.path.getsize(big) // 2)
  warnings = []
  step, restored, meta = checkpoint.restore_latest(mngr, jax.eval_shape(lambda: states[1]),
                                                   warn=warnings.append)
  assert step == 1 and meta["periods_done"] == 1 and tree_equal(restored, states[1])
  assert len(warnings) == 1 and "\n" not in warnings[0] and "step 2" in warnings[0], warnings
  assert mngr.all_steps() == [1]          # the damaged one is gone: step 2 can be saved again
  checkpoint.save_checkpoint(mngr, 2, states[2], {"periods_done": 2, "rows": []})
  assert checkpoint.verify(mngr, 2) is None
  # a checkpoint without its manifest (killed mid-save) is not intact; none intact: an error
  os.remove(os.path.join(checkpoint.step_dir(mngr, 2), checkpoint.MANIFEST))
  with open(_files(checkpoint.step_dir(mngr, 1))[0], "ab") as f:
    f.write(b"x")
  with pytest.raises(ValueError, match="no intact checkpoint .*step 2: no manifest.*step 1"):
    checkpoint.restore_latest(mngr, jax.eval_shape(lambda: states[1]), warn=warnings.append)
  mngr.close()

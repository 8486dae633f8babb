"""Orbax checkpoints of a runner state round-trip exactly (keys, empty leaves included)."""
from __future__ import annotations

import jax
import jax.numpy as jnp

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

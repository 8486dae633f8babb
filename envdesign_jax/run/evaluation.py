"""A saved run's policies tested on its eval condition with some traced env factors changed
(the study's generalisation tests)."""
from __future__ import annotations

import functools

import jax
import numpy as np
import pandas as pd

from envdesign_jax.run.conditions import condition_label, condition_params
from envdesign_jax.run.programs import load_policies
from envdesign_jax.td3 import run_episodes


def evaluate_run(run_dir: str, n_episodes: int = 10, seed: int = 12345, step: int | None = None,
                 env=None, **factors):
  """Tests a run's checkpointed policies on its eval condition with ``factors`` overridden
  (traced env factors). ``env``: the Env object the run trained on when it was not a robot
  name. Returns a DataFrame: condition, seed, test_return, test_return_std, test_length."""
  td3, agent, record = load_policies(run_dir, step, env)
  conditions = record["conditions"]
  _, eval_params, _ = condition_params(td3.env, td3.config,
                                       {**record["eval_kwargs"], **factors}, conditions)

  def one(actor, params, key):
    return run_episodes(td3.env, params, functools.partial(td3.nets.actor, actor), key,
                        n_episodes, td3.eval_max_steps)

  key = jax.random.PRNGKey(seed)
  f = jax.jit(jax.vmap(jax.vmap(one, in_axes=(0, None, None)), in_axes=(0, 0, None)))
  ret, length = jax.device_get(f(agent.actor, eval_params, key))
  rows = []
  for i, c in enumerate(conditions):
    for j, s in enumerate(record["seeds"]):
      rows.append({"condition": condition_label(c), **c, **factors, "seed": s,
                   "test_return": float(np.mean(ret[i, j])),
                   "test_return_std": float(np.std(ret[i, j])),
                   "test_length": float(np.mean(length[i, j]))})
  return pd.DataFrame(rows)

"""A saved run's policies tested on its eval condition with some traced env factors changed
(the study's generalisation tests)."""
from __future__ import annotations

import functools
import os

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

from envdesign_jax import policy as policy_lib
from envdesign_jax.run.conditions import condition_label, condition_params
from envdesign_jax.run.export import stale_export
from envdesign_jax.run.programs import check_env, load_policies, make_env
from envdesign_jax.td3 import TD3Config, run_episodes
from envdesign_jax.td3.repeat import condition_repeat, eval_env_steps


def _policies(run_dir: str, step: int | None, env, factors: dict):
  """(env, nets, actor [C, S, ...], eval params [C], eval_max_steps, record): the exported
  policy (run_dir/policy, envdesign_jax.policy) when there is one and ``step`` is None, else
  the checkpoint (run.programs.load_policies); a policy/ older than the latest checkpoint
  (run.export.stale_export) is skipped with a note. ``factors`` override every condition's
  test-env factors."""
  if not os.path.isfile(os.path.join(run_dir, "config.json")):
    raise ValueError(f"{run_dir!r} is not a run folder (no config.json there): pass a folder "
                     "that train_run or python -m envdesign_jax.train wrote")
  exported = step is None and os.path.isdir(os.path.join(run_dir, policy_lib.POLICY_DIR))
  why = stale_export(run_dir) if exported else None
  if why:
    print(f"note: {why}; evaluating the latest checkpoint instead")
  if exported and not why:
    nets, actor, info = policy_lib.load_policies(run_dir)
    check_env(run_dir, info["run_config"], env)
    env = env if env is not None else make_env(info["robot"], info["env_kwargs"])
    values = [{**c["eval_factors"], **factors} for c in info["conditions"]]   # all test factors
    _, eval_params, _ = condition_params(env, TD3Config.from_dict(info["run_config"]["td3"]),
                                         None, values)
    return env, nets, actor, eval_params, info["eval_max_steps"], info["run_config"]
  td3, agent, record = load_policies(run_dir, step, env)
  _, eval_params, _ = condition_params(td3.env, td3.config,
                                       {**record["eval_kwargs"], **factors}, record["conditions"])
  return td3.env, td3.nets, agent.actor, eval_params, td3.eval_max_steps, record


def start_keys(key_seed: int, seeds) -> jax.Array:
  """[len(seeds)] keys of test starts, one per training seed: fold_in(PRNGKey(key_seed), seed).
  A policy's starts depend on its seed only, not on its place in the batch or on the other
  seeds, and a run's seeds together cover len(seeds) draws instead of one."""
  base = jax.random.PRNGKey(key_seed)
  return jnp.stack([jax.random.fold_in(base, int(s)) for s in seeds])


def evaluate_run(run_dir: str, n_episodes: int = 10, seed: int = 12345, step: int | None = None,
                 env=None, per_episode: bool = False, **factors):
  """Tests a run's trained policies (its exported policy, or with ``step`` that checkpoint) on
  its eval condition with ``factors`` overridden (traced env factors). ``env``: the Env object
  the run trained on when it was not a robot name. Each seed's policies start from their own
  ``n_episodes`` initial states (start_keys(seed, run seeds)), the same for every condition and
  every ``factors``, so comparisons stay paired by seed. Returns a
  DataFrame: condition, seed, test_return, test_return_std, test_length; with ``per_episode``
  one row per test episode instead: condition, seed, episode, return, length."""
  env, nets, actor, eval_params, max_steps, record = _policies(run_dir, step, env, factors)
  conditions = record["conditions"]
  td3 = record["td3"]
  held = int(td3.get("max_repeat", 0)) >= 1        # each condition acts every `repeat` steps
  repeats = jnp.asarray([float(condition_repeat(td3, c)) for c in conditions])
  env_steps = eval_env_steps(env.episode_length, td3["eval_max_steps"],
                             int(td3.get("max_repeat", 0)))

  def one(actor, params, key, k):
    extra = {"repeat": k, "max_env_steps": env_steps} if held else {}
    return run_episodes(env, params, functools.partial(nets.actor, actor), key, n_episodes,
                        max_steps, **extra)

  f = jax.jit(jax.vmap(jax.vmap(one, in_axes=(0, None, 0, None)), in_axes=(0, 0, None, 0)))
  ret, length = jax.device_get(f(actor, eval_params, start_keys(seed, record["seeds"]),
                                 repeats))
  rows = []
  for i, c in enumerate(conditions):
    for j, s in enumerate(record["seeds"]):
      if per_episode:
        rows += [{"condition": condition_label(c), **c, **factors, "seed": s, "episode": m,
                  "return": float(ret[i, j, m]), "length": int(length[i, j, m])}
                 for m in range(n_episodes)]
        continue
      rows.append({"condition": condition_label(c), **c, **factors, "seed": s,
                   "test_return": float(np.mean(ret[i, j])),
                   "test_return_std": float(np.std(ret[i, j])),
                   "test_length": float(np.mean(length[i, j]))})
  return pd.DataFrame(rows)

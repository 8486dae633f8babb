"""What the study's later stages take from trained runs: the gait period of a trained controller
(the phase variable's T), the controller itself (the pre-trained representation), and every
trained policy tested on other factor values (the ISD generalisation table)."""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

from envdesign_jax import stats
from envdesign_jax.observation import estimate_period
from envdesign_jax.run import condition_params, load_policies, start_keys
from envdesign_jax.run.conditions import condition_label
from envdesign_jax.run.summary import without_diverged
from envdesign_jax.study.jobs import Folder, Job, job_curves
from envdesign_jax.td3 import run_episodes


def best_seed(job: Job, folder: Folder) -> int:
  """The seed of ``job`` with the highest final test return (mean of its last 3 evaluations):
  the 'previously trained controller' of the phase and representation conditions. A seed
  whose training diverged (NaN evaluations) is never picked."""
  curves = job_curves(job, folder)
  finite = without_diverged(curves)
  if not len(finite):
    raise ValueError(f"{folder.path}: every seed of {condition_label(dict(job.traced))} diverged "
                     f"({sorted(set(curves['seed']))}), so none can be the trained controller")
  scores = stats.per_seed_scores(finite, by=("condition",))
  return int(scores.sort_values(["final", "seed"], ascending=[False, True]).iloc[0]["seed"])


def _refuse_held(td3, path: str, what: str) -> None:
  """A held program's policies (max_repeat: each acts every `repeat` env steps) are not rolled
  out here (these roll-outs act every env step): refused, not misread."""
  if td3.held:
    raise ValueError(f"{path}: a held program's policies (max_repeat {td3.config.max_repeat}) "
                     f"cannot be {what} (built for the static programs only)")


def _policy(td3, agent, i: int, j: int):
  actor = jax.tree.map(lambda x: jnp.asarray(x)[i, j], agent.actor)
  return functools.partial(td3.nets.actor, actor)


def gait_period(job: Job, folder: Folder, seed: int, max_steps: int = 1000) -> dict:
  """The gait period T (seconds) of ``job``'s policy of ``seed`` in ``folder``: one deterministic
  episode on its test env, each actuated joint's angle (the observation's normalised position,
  obs[8 + 2 k]) traced until the episode ends, observation.estimate_period of each, T the median
  of the joints whose trace repeats within its first half (two cycles at least).
  Returns {"period", "per_joint", "steps", "seed"} and, when no joint repeats (a policy that
  falls at once, or one whose joints only drift), "period": None and "reason"."""
  td3, agent, record = load_policies(folder.path)
  _refuse_held(td3, folder.path, "read for a gait period")
  i, j = folder.condition_index(job), list(record["seeds"]).index(seed)
  _, eval_params, _ = condition_params(td3.env, td3.config, record["eval_kwargs"],
                                       record["conditions"])
  params = jax.tree.map(lambda x: x[i], eval_params)
  env, policy = td3.env, _policy(td3, agent, i, j)

  def roll(key):
    def body(s, _):
      s2 = env.step_state(params, s, jnp.clip(policy(s.obs), -1.0, 1.0))
      return s2, (s2.obs, (s2.terminated + s2.truncated) > 0)
    _, out = jax.lax.scan(body, env.reset_state(params, key), None, length=max_steps)
    return out

  obs, done = jax.device_get(jax.jit(roll)(jax.random.PRNGKey(seed)))
  n = int(np.argmax(done)) + 1 if done.any() else max_steps
  dt = float(env.control_dt) * int(env.action_repeat)
  per_joint, reasons = [], []
  for k in range(env.action_size):
    try:
      per_joint.append(estimate_period(obs[:n, 8 + 2 * k], dt))
    except ValueError as e:
      reasons.append(f"joint {k}: {e}")
  out = {"seed": seed, "steps": n, "dt": dt, "per_joint": per_joint}
  if per_joint:
    out["period"] = float(np.median(per_joint))
  else:
    out["period"], out["reason"] = None, "; ".join(reasons[:2])
  return out


def check_baseline_first(job: Job, folder: Folder) -> None:
  """A clear error unless ``job`` is condition 0 of ``folder``: run.representation takes a
  folder's condition 0 as the actor it names (the baseline is put first in its group,
  jobs.group_jobs)."""
  if folder.condition_index(job) != 0:
    raise ValueError(f"{folder.path}: the baseline is not its condition 0, so its actor cannot "
                     "be named as a representation")


# what the cross-test's rows were drawn with (runner caches rows by it: rows of another draw
# are tested again): every seed's own key (run.start_keys)
KEY_SEED = 12345
DRAW = f"key {KEY_SEED} folded with the seed"


def cross_test(folder: Folder, jobs: list[Job], factor: str, values,
               n_episodes: int) -> pd.DataFrame:
  """Every policy of ``jobs`` (all in ``folder``) tested on its test env with ``factor`` set to
  each of ``values``, in one program. Each seed's policies start from their own draw of
  ``n_episodes`` initial states (start_keys of KEY_SEED: the draw DRAW names), the same for
  every condition and test value, so comparisons stay paired by seed and a cell's mean covers
  len(seeds) x n_episodes starts.
  Returns rows: condition (the run's label), seed, test_value, test_return (mean over
  n_episodes episodes)."""
  td3, agent, record = load_policies(folder.path)
  _refuse_held(td3, folder.path, "cross-tested")
  idx = [folder.condition_index(j) for j in jobs]
  per_value = [condition_params(td3.env, td3.config, {**record["eval_kwargs"], factor: v},
                                record["conditions"])[1] for v in values]
  params = jax.tree.map(lambda *xs: jnp.stack([x[jnp.asarray(idx)] for x in xs]), *per_value)
  actors = jax.tree.map(lambda x: jnp.asarray(x)[jnp.asarray(idx)], agent.actor)

  def one(actor, p, key):
    ret, _ = run_episodes(td3.env, p, functools.partial(td3.nets.actor, actor), key,
                          n_episodes, td3.eval_max_steps)
    return jnp.mean(ret)

  over_seeds = jax.vmap(one, in_axes=(0, None, 0))
  over_conds = jax.jit(jax.vmap(over_seeds, in_axes=(0, 0, None)))
  # one compiled program per call, run once per test value (the same keys for every value):
  # a third vmap over the values made XLA's CPU backend (jaxlib 0.10.2, fusion emitters on, as
  # outside the tests) crash with a segmentation fault while running the program
  keys = start_keys(KEY_SEED, record["seeds"])
  ret = np.stack([np.asarray(jax.device_get(over_conds(actors, jax.tree.map(lambda x: x[v],
                                                                            params), keys)))
                  for v in range(len(values))])
  rows = []
  for v, value in enumerate(values):
    for c, job in enumerate(jobs):
      for s, seed in enumerate(record["seeds"]):
        rows.append({"condition": condition_label(dict(job.traced)), "seed": int(seed),
                     "test_value": float(value), "test_return": float(ret[v, c, s])})
  return pd.DataFrame(rows)

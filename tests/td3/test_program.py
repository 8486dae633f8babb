"""The training program on toy envs with known answers: Q values of chains (one program, three
conditions), vmap(train)(keys)[i] == train(keys[i]), learning, the start phase, action repeat,
no conditional or while_loop in a period, the update order.

Compiled programs are shared through module-scope fixtures; networks and runs are tiny.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax
from envdesign_jax import td3 as td3_lib
from envdesign_jax.td3 import TD3Config
from tests.helpers import toy_envs

GAMMA = 0.9


@pytest.fixture(scope="module")
def chain_run():
  env = toy_envs.DiscountedChain(length=5)
  cfg = TD3Config(total_steps=3000, start_steps=200, eval_every=1000, eval_episodes=1,
                  hidden_sizes=(32, 32), batch_size=64)
  train = td3_lib.make_train(cfg, env)
  base = env.default_params
  # 0: one-step episodes, constant reward 2, a natural ending: Q = 2
  # 1: length 5, time limit bootstrapped (infinite bootstrap): Q = 1 / (1 - gamma) everywhere
  # 2: length 5, time limit terminal: Q(t) = (1 - gamma^(5 - t)) / (1 - gamma)
  tp = base.replace(length=jnp.array([1.0, 5.0, 5.0]), terminal=jnp.array([1.0, 0.0, 0.0]),
                    reward=jnp.array([2.0, 1.0, 1.0]), action_scale=jnp.ones(3))
  ap = td3_lib.agent_params(cfg, infinite_bootstrap=jnp.array([0.0, 1.0, 0.0]),
                            discount=jnp.full(3, GAMMA), tau=jnp.full(3, 0.05))
  out = jax.jit(jax.vmap(train, in_axes=(None, 0, 0, 0)))(jax.random.PRNGKey(0), tp, tp, ap)
  return train.td3, out


def _q(td3, out, cond, obs, action):
  critic = jax.tree.map(lambda x: x[cond], out.state.agent.critic)
  obs = jnp.asarray(obs, jnp.float32)[:, None]
  return [np.asarray(q) for q in td3.nets.q(critic, obs, jnp.full(obs.shape, action))]


@pytest.mark.parametrize("action", [-0.7, 0.0, 0.9])
def test_q_constant_reward_one_step(chain_run, action):
  td3, out = chain_run
  for q in _q(td3, out, 0, [0.0], action):
    np.testing.assert_allclose(q, 2.0, atol=0.05)


def test_q_discounted_chain_with_and_without_bootstrap(chain_run):
  td3, out = chain_run
  t = np.arange(5)
  for action in (-0.5, 0.5):
    for q in _q(td3, out, 1, t / 5, action):       # bootstrapped: the infinite sum
      np.testing.assert_allclose(q, 1 / (1 - GAMMA), rtol=0.05)
    expected = (1 - GAMMA ** (5 - t)) / (1 - GAMMA)
    for q in _q(td3, out, 2, t / 5, action):       # terminal time limit: the finite sum
      np.testing.assert_allclose(q, expected, rtol=0.05, atol=0.1)


# ----------------------------------------------------------------------------------------------
# Point mass: vmap(train)(keys)[i] == train(keys[i]); learning; the start phase
# ----------------------------------------------------------------------------------------------

PM_CFG = TD3Config(total_steps=3000, start_steps=500, eval_every=500, eval_episodes=8,
                   hidden_sizes=(64, 64))


@pytest.fixture(scope="module")
def point_mass():
  env = toy_envs.PointMass()
  train = td3_lib.make_train(PM_CFG, env)
  keys = jax.random.split(jax.random.PRNGKey(42), 3)
  batched = jax.jit(jax.vmap(train))(keys)
  single = jax.jit(train)(keys[1])
  return train.td3, keys, batched, single


def test_vmap_over_seeds_equals_single_seed(point_mass):
  _, _, batched, single = point_mass
  for k in single.metrics:
    np.testing.assert_allclose(batched.metrics[k][1], single.metrics[k], rtol=1e-5, atol=1e-5,
                               err_msg=k)
  for x, y in zip(jax.tree.leaves(batched.state.agent.actor),
                  jax.tree.leaves(single.state.agent.actor), strict=True):
    np.testing.assert_allclose(x[1], y, rtol=1e-5, atol=1e-5)
  # and the seeds differ from each other
  assert not np.allclose(batched.metrics["test_return"][0], batched.metrics["test_return"][2])


def test_point_mass_learns(point_mass):
  _, _, batched, _ = point_mass
  ret = np.asarray(batched.metrics["test_return"])        # [seed, eval]
  start = ret[:, :2].mean()                                # evaluations before any update
  final = ret[:, -2:].mean()
  assert start < -25.0, ret
  assert final > -12.0 and final > start + 20.0, ret


def test_start_phase_has_no_updates(point_mass):
  td3, _, batched, _ = point_mass
  m = batched.metrics
  steps = np.asarray(m["env_steps"][0])
  np.testing.assert_array_equal(steps, np.arange(0, 3001, 500))
  in_start = steps <= PM_CFG.start_steps
  assert np.all(np.isnan(np.asarray(m["critic_loss"])[:, in_start]))
  assert np.all(np.isfinite(np.asarray(m["critic_loss"])[:, ~in_start]))
  n_updates = np.asarray(batched.state.agent.n_updates)
  np.testing.assert_array_equal(n_updates, PM_CFG.total_steps - PM_CFG.start_steps)


@pytest.mark.parametrize("k", [1, 2, 4])
def test_action_repeat_takes_one_gradient_step_per_k_env_steps(k):
  """An env whose agent step is k env steps (EnvConfig.action_repeat; here a toy env that says
  so): the budget and the evaluation grid stay in env steps, the agent takes total/k steps, and
  the critic is updated once per agent step after the start phase: 1/k the gradient steps."""

  class Repeated(toy_envs.ConstantReward):
    action_repeat = k

  cfg = TD3Config(total_steps=800, start_steps=160, eval_every=160, eval_episodes=1,
                  hidden_sizes=(4,), batch_size=4)
  train = td3_lib.make_train(cfg, Repeated())
  out = jax.jit(train)(jax.random.PRNGKey(0))
  np.testing.assert_array_equal(np.asarray(out.metrics["env_steps"]), np.arange(0, 801, 160))
  assert int(out.state.agent_steps) == 800 // k
  assert int(out.state.buffer.size) == 800 // k
  assert int(out.state.agent.n_updates) == (800 - 160) // k
  m = out.metrics                              # no updates before the start phase ends
  assert np.all(np.isnan(np.asarray(m["critic_loss"])[:2]))
  assert np.all(np.isfinite(np.asarray(m["critic_loss"])[2:]))


def _primitives(jaxpr, seen=None):
  """Every primitive name in a closed jaxpr, sub-jaxprs (scan bodies, branches) included."""
  seen = set() if seen is None else seen
  for eqn in jaxpr.eqns:
    seen.add(eqn.primitive.name)
    for v in eqn.params.values():
      for sub in (v if isinstance(v, (list, tuple)) else [v]):
        inner = getattr(sub, "jaxpr", None)
        if inner is not None:
          _primitives(inner if hasattr(inner, "eqns") else inner.jaxpr, seen)
  return seen


def test_period_has_no_conditional_and_no_while_loop():
  """A Hopper training period (start phase or not) with the evaluations a GPU runs: no
  conditional and no while_loop anywhere, MJX's physics included (on a GPU each one reads a
  predicate back to the host and drains the device); loops are fixed-length scans only."""
  env = envdesign_jax.make("hopper")
  program = td3_lib.TD3(TD3Config(total_steps=100, start_steps=20, eval_every=100,
                                  eval_episodes=2, hidden_sizes=(4,), batch_size=4), env,
                        eval_early_exit=False)
  state = jax.eval_shape(jax.vmap(program.init), jax.random.split(jax.random.PRNGKey(0), 2))
  jaxpr = jax.make_jaxpr(jax.vmap(program.run_period, in_axes=(0, None)))(state, jnp.int32(0))
  prims = _primitives(jaxpr.jaxpr)
  assert "scan" in prims
  assert not prims & {"cond", "while"}, sorted(prims & {"cond", "while"})


def test_start_phase_period_leaves_the_agent_untouched(point_mass):
  """The start phase computes the updates and drops them with a select: after a period wholly
  in it the agent is bit for bit the initial one."""
  td3 = point_mass[0]
  keys = jax.random.split(jax.random.PRNGKey(7), 2)
  state = jax.jit(jax.vmap(td3.init))(keys)
  after, m = jax.jit(jax.vmap(td3.run_period, in_axes=(0, None)))(state, jnp.int32(0))
  for x, y in zip(jax.tree.leaves(state.agent), jax.tree.leaves(after.agent), strict=True):
    np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
  assert np.all(np.isnan(np.asarray(m["critic_loss"])))
  np.testing.assert_array_equal(np.asarray(after.buffer.size), td3.period_steps)


def test_a_learning_group_is_the_reference_update_order(point_mass):
  """One group after the start phase equals, to float32 round-off, the TD3 reference order
  composed here by hand from the same keys: act, step, store, sample, critic update, again,
  then the actor and target update on the last batch."""
  td3 = point_mass[0]
  nets, ap, tp = td3.nets, td3.agent_params, td3.train_params
  state = jax.jit(td3.init)(jax.random.PRNGKey(3))
  state = jax.jit(lambda s: td3.run_period(s, 0)[0])(state)        # fill the start phase
  first = td3.start_agent_steps
  got = jax.jit(lambda s: td3._group(s, jnp.int32(first), tp, ap))(state)

  def by_hand(s):
    for _ in range(td3.config.policy_freq):
      key, _, k_act, k_batch, k_noise = jax.random.split(s.key, 5)
      a = nets.actor(s.agent.actor, s.env_state.obs)
      a = jnp.clip(a + ap.expl_noise * jax.random.normal(k_act, a.shape), -1.0, 1.0)
      s = td3._env_step(s.replace(key=key), a, tp)
      batch = td3_lib.buffer.sample(s.buffer, k_batch, td3.config.batch_size)
      agent, _ = td3_lib.critic_update(nets, ap, s.agent, batch, k_noise)
      s = s.replace(agent=agent)
    agent, _ = td3_lib.actor_update(nets, ap, s.agent, batch)
    return s.replace(agent=agent)

  want = by_hand(state)
  for x, y in zip(jax.tree.leaves(got.agent), jax.tree.leaves(want.agent), strict=True):
    np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=2e-5, atol=2e-6)
  np.testing.assert_array_equal(np.asarray(got.buffer.obs), np.asarray(want.buffer.obs))
  assert int(got.agent.n_updates) == td3.config.policy_freq


def test_step_counts_must_fit_policy_freq():
  with pytest.raises(ValueError, match="policy_freq"):
    td3_lib.TD3(TD3Config(total_steps=1000, start_steps=101, eval_every=500),
                toy_envs.PointMass())

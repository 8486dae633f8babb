"""The TD3 target by hand, and the updates as the program composes them: a critic step every
agent step, the delayed actor step and soft target updates after it."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from envdesign_jax import td3
from envdesign_jax.td3 import TD3Config


def _crafted_critic(a, b):
  """A critic MLP (hidden 2, 2) on [obs, action] with Q = a * relu(obs) + b, ignoring action."""
  z = lambda *s: jnp.zeros(s, jnp.float32)
  return {"params": {
      "Dense_0": {"kernel": z(2, 2).at[0, 0].set(1.0), "bias": z(2)},
      "Dense_1": {"kernel": z(2, 2).at[0, 0].set(1.0), "bias": z(2)},
      "Dense_2": {"kernel": z(2, 1).at[0, 0].set(a), "bias": jnp.full((1,), b, jnp.float32)},
  }}


@pytest.fixture(scope="module")
def target_setup():
  nets = td3.Networks(1, 1, (2, 2))
  agent = td3.init_agent(nets, jax.random.PRNGKey(0))
  # Q1 = 2 relu(s') + 1, Q2 = 3 relu(s') - 1: min is Q2 at s' = 0.5 (0.5), Q1 at s' = 3 (7).
  agent = agent.replace(critic_target={"q1": _crafted_critic(2.0, 1.0),
                                       "q2": _crafted_critic(3.0, -1.0)})
  batch = td3.Batch(
      obs=jnp.zeros((5, 1)), action=jnp.zeros((5, 1)),
      reward=jnp.array([1.0, 2.0, 3.0, 4.0, 5.0]),
      next_obs=jnp.array([[0.5], [3.0], [3.0], [0.5], [0.5]]),
      terminated=jnp.array([0.0, 0.0, 1.0, 0.0, 1.0]),
      truncated=jnp.array([0.0, 1.0, 0.0, 1.0, 1.0]))
  return nets, agent, batch


@pytest.mark.parametrize("bootstrap, expected", [
    # time limit terminal: only the row that neither fell nor hit the limit bootstraps
    (False, [1 + 0.99 * 0.5, 2.0, 3.0, 4.0, 5.0]),
    # infinite bootstrap: time-limit rows bootstrap too; falls (rows 2 and 4) never do
    (True, [1 + 0.99 * 0.5, 2 + 0.99 * 7.0, 3.0, 4 + 0.99 * 0.5, 5.0]),
])
def test_td3_target_hand_computed(target_setup, bootstrap, expected):
  nets, agent, batch = target_setup
  ap = td3.agent_params(TD3Config(), infinite_bootstrap=float(bootstrap), policy_noise=0.0)
  noise = jax.random.normal(jax.random.PRNGKey(1), batch.action.shape)
  y = td3.td3_target(nets, ap, agent, batch, noise)
  np.testing.assert_allclose(np.asarray(y), expected, rtol=1e-6)


def _same(x, y):
  return all(np.array_equal(p, q) for p, q in zip(jax.tree.leaves(x), jax.tree.leaves(y),
                                                   strict=True))


def test_critic_step_then_delayed_actor_step(target_setup):
  """critic_update moves the critics only; actor_update on the updated agent (the program's
  order) moves the actor and soft-updates both targets towards the current nets."""
  nets, _, batch = target_setup
  agent = td3.init_agent(nets, jax.random.PRNGKey(3))
  ap = td3.agent_params(TD3Config())
  a1, closs = td3.critic_update(nets, ap, agent, batch, jax.random.PRNGKey(4))
  assert _same(a1.actor, agent.actor) and _same(a1.critic_target, agent.critic_target)
  assert _same(a1.actor_target, agent.actor_target)
  assert not _same(a1.critic, agent.critic) and np.isfinite(closs)
  assert int(a1.n_updates) == 1
  a2, aloss = td3.actor_update(nets, ap, a1, batch)
  assert np.isfinite(aloss) and _same(a2.critic, a1.critic) and int(a2.n_updates) == 1
  assert not _same(a2.actor, a1.actor)
  # soft updates: target' = tau * net' + (1 - tau) * target (critic: the updated critic)
  for target, net, new in ((a1.critic_target, a1.critic, a2.critic_target),
                           (a1.actor_target, a2.actor, a2.actor_target)):
    exp = jax.tree.map(lambda t, c: 0.005 * c + 0.995 * t, target, net)
    for x, y in zip(jax.tree.leaves(exp), jax.tree.leaves(new), strict=True):
      np.testing.assert_allclose(x, y, rtol=1e-6, atol=1e-7)

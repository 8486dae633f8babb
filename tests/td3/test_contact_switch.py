"""The "contacts removed" condition as a traced switch (params.contact_flags): the env zeroes the
observed flags and nothing else, and TD3 sizes the first layers to the inputs a run observes, so
a run at contact_flags = 0 is a run without the flags (config.contacts=False) that can share a
program with the baseline. References: the static no-contacts env, and a network built without
the masked inputs."""
from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax as E
from envdesign_jax.td3 import TD3, Batch, TD3Config, agent_params, init_agent
from envdesign_jax.td3.losses import actor_update, critic_update
from envdesign_jax.td3.networks import Networks


def _rollout(env, params, key, actions):
  def body(s, a):
    s = env.step_state(params, s, a)
    return s, (s.obs, s.reward, s.terminated, s.data.qpos)
  return jax.jit(lambda p, k: jax.lax.scan(body, env.reset_state(p, k), actions)[1])(params, key)


def test_hopper_with_the_flags_switched_off_observes_zeros_there_and_nothing_else_changes():
  env = E.make("hopper")
  where = env.contact_slice
  assert where == slice(14, 15) and env.observation_size == 15
  actions = jax.random.uniform(jax.random.PRNGKey(1), (40, 3), minval=-1.0, maxval=1.0)
  key = jax.random.PRNGKey(0)
  on = _rollout(env, env.default_params, key, actions)
  off = _rollout(env, env.default_params.with_values(contact_flags=0.0), key, actions)
  assert np.asarray(on[0][:, where]).max() == 1.0        # the foot touched: flags were 1
  assert np.all(np.asarray(off[0][:, where]) == 0.0)
  rest = np.r_[0:where.start, where.stop:env.observation_size]
  np.testing.assert_array_equal(np.asarray(off[0])[:, rest], np.asarray(on[0])[:, rest])
  for a, b in zip(on[1:], off[1:]):                       # reward, endings, physics: the same
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
  # the env without the flags (static) observes the same entries
  bare = E.make("hopper", contacts=False)
  assert bare.contact_slice is None and bare.observation_size == 14
  ref = _rollout(bare, bare.default_params, key, actions)
  np.testing.assert_allclose(np.asarray(off[0])[:, rest], np.asarray(ref[0]), atol=1e-6)


@pytest.mark.parametrize("bad", [0.5, -1.0, 2.0])
def test_contact_flags_is_a_switch(bad):
  with pytest.raises(ValueError, match=r"contact_flags must be 0 or 1 \(a switch\), got"):
    E.make("hopper", contact_flags=bad)


OBS, ACT, HID, MASKED = 15, 3, (32, 32), 11


def _keep():
  return jnp.ones((OBS,), jnp.float32).at[MASKED].set(0.0)


def _reduced(params):
  """The same MLP parameters without the masked input's row (a network of OBS - 1 inputs)."""
  first = params["params"]["Dense_0"]
  rows = np.r_[0:MASKED, MASKED + 1:first["kernel"].shape[0]]
  return {"params": {**params["params"],
                     "Dense_0": {"kernel": first["kernel"][rows], "bias": first["bias"]}}}


def test_masked_inputs_get_zero_rows_and_the_first_layers_the_init_of_the_smaller_fan_in():
  nets = Networks(OBS, ACT, HID)
  key = jax.random.PRNGKey(3)
  plain_actor, plain_critic = nets.init(key)
  actor, critic = nets.init(key, _keep())
  for got, plain, fan_in in [(actor, plain_actor, OBS)] + [
      (critic[q], plain_critic[q], OBS + ACT) for q in ("q1", "q2")]:
    k, k0 = got["params"]["Dense_0"]["kernel"], plain["params"]["Dense_0"]["kernel"]
    b, b0 = got["params"]["Dense_0"]["bias"], plain["params"]["Dense_0"]["bias"]
    assert np.all(np.asarray(k[MASKED]) == 0.0)
    scale = math.sqrt(fan_in / (fan_in - 1))
    rows = np.r_[0:MASKED, MASKED + 1:fan_in]
    np.testing.assert_allclose(np.asarray(k[rows]), np.asarray(k0[rows]) * scale, rtol=1e-6)
    np.testing.assert_allclose(np.asarray(b), np.asarray(b0) * scale, rtol=1e-6)
    # drawn from U(+-1/sqrt(fan_in - 1)): past the full fan-in's bound, within the smaller one's
    bound = 1.0 / math.sqrt(fan_in - 1)
    assert np.abs(np.asarray(k)).max() <= bound * (1 + 1e-6)
    assert np.abs(np.asarray(k)).max() > 1.0 / math.sqrt(fan_in)
    # later layers are untouched
    np.testing.assert_array_equal(np.asarray(got["params"]["Dense_1"]["kernel"]),
                                  np.asarray(plain["params"]["Dense_1"]["kernel"]))
  # all inputs kept: bit for bit the plain init (the default runs of a shared program)
  same = nets.init(key, jnp.ones((OBS,), jnp.float32))
  jax.tree.map(lambda a, b: np.testing.assert_array_equal(np.asarray(a), np.asarray(b)),
               same, (plain_actor, plain_critic))


def test_a_masked_agent_acts_and_learns_as_the_agent_without_that_input():
  """One critic and one actor update on the same batch: the masked agent (its input reading 0
  in the batch) and the agent of OBS - 1 inputs built from the same numbers end equal, and the
  masked rows stay 0."""
  full, small = Networks(OBS, ACT, HID), Networks(OBS - 1, ACT, HID)
  agent = init_agent(full, jax.random.PRNGKey(4), _keep())
  cut = lambda a: a.replace(**{k: jax.tree.map(lambda x: x, _reduced(getattr(a, k)))
                               for k in ("actor", "actor_target")},
                            **{k: {q: _reduced(v) for q, v in getattr(a, k).items()}
                               for k in ("critic", "critic_target")})
  small_agent = cut(agent)
  small_agent = small_agent.replace(
      actor_opt=init_agent(small, jax.random.PRNGKey(0)).actor_opt,
      critic_opt=init_agent(small, jax.random.PRNGKey(0)).critic_opt)
  k = jax.random.split(jax.random.PRNGKey(5), 4)
  obs = jax.random.normal(k[0], (64, OBS)).at[:, MASKED].set(0.0)
  nxt = jax.random.normal(k[1], (64, OBS)).at[:, MASKED].set(0.0)
  act = jax.random.uniform(k[2], (64, ACT), minval=-1.0, maxval=1.0)
  rew = jax.random.normal(k[3], (64,))
  z = jnp.zeros((64,))
  drop = lambda x: jnp.delete(x, MASKED, axis=1)
  batch = Batch(obs=obs, action=act, reward=rew, next_obs=nxt, terminated=z, truncated=z)
  small_batch = Batch(obs=drop(obs), action=act, reward=rew, next_obs=drop(nxt), terminated=z,
                      truncated=z)
  # the masked input's value does not matter to the masked actor
  noisy = obs.at[:, MASKED].set(7.0)
  np.testing.assert_allclose(np.asarray(full.actor(agent.actor, noisy)),
                             np.asarray(small.actor(small_agent.actor, drop(obs))), atol=1e-6)
  ap = agent_params(TD3Config())
  a1, c1 = critic_update(full, ap, agent, batch, jax.random.PRNGKey(6))
  a2, c2 = critic_update(small, ap, small_agent, small_batch, jax.random.PRNGKey(6))
  a1, l1 = actor_update(full, ap, a1, batch)
  a2, l2 = actor_update(small, ap, a2, small_batch)
  np.testing.assert_allclose([c1, l1], [c2, l2], rtol=1e-5)
  for name in ("actor", "actor_target"):
    np.testing.assert_allclose(np.asarray(a1.__getattribute__(name)["params"]["Dense_0"]
                                          ["kernel"][MASKED]), 0.0)
    jax.tree.map(lambda x, y: np.testing.assert_allclose(np.asarray(x), np.asarray(y),
                                                         rtol=1e-5, atol=1e-6),
                 _reduced(getattr(a1, name)), getattr(a2, name))
  for name in ("critic", "critic_target"):
    for q in ("q1", "q2"):
      assert np.all(np.asarray(getattr(a1, name)[q]["params"]["Dense_0"]["kernel"][MASKED])
                    == 0.0)
      jax.tree.map(lambda x, y: np.testing.assert_allclose(np.asarray(x), np.asarray(y),
                                                           rtol=1e-5, atol=1e-6),
                   _reduced(getattr(a1, name)[q]), getattr(a2, name)[q])


def test_td3_init_masks_the_contact_inputs_of_a_run_without_them_and_no_others():
  env = E.make("hopper")
  cfg = TD3Config(total_steps=2000, start_steps=1000, eval_every=1000, hidden_sizes=(16, 16))
  td3 = TD3(cfg, env)
  key = jax.random.PRNGKey(7)
  init = jax.jit(td3.init)
  on = init(key, env.default_params)
  off = init(key, env.default_params.with_values(contact_flags=0.0))
  where = env.contact_slice
  assert np.all(np.asarray(off.agent.actor["params"]["Dense_0"]["kernel"][where]) == 0.0)
  assert np.all(np.asarray(off.agent.critic["q1"]["params"]["Dense_0"]["kernel"][where]) == 0.0)
  # with the flags on, the agent is the plain init of the same key, bit for bit
  k_net = jax.random.split(key, 4)[0]
  plain = init_agent(td3.nets, k_net)
  jax.tree.map(lambda a, b: np.testing.assert_array_equal(np.asarray(a), np.asarray(b)),
               on.agent.actor, plain.actor)
  jax.tree.map(lambda a, b: np.testing.assert_array_equal(np.asarray(a), np.asarray(b)),
               on.agent.critic, plain.critic)


def test_extra_inputs_that_would_take_the_contact_flags_are_refused():
  env = E.make("hopper")           # no phase: its last entry is the contact flag
  cfg = TD3Config(total_steps=2000, start_steps=1000, eval_every=1000, hidden_sizes=(16, 16),
                  extra_dims=2)
  with pytest.raises(ValueError, match=r"extra_dims \(2\) takes the observation's contact flags"):
    TD3(cfg, env).init(jax.random.PRNGKey(0), env.default_params)


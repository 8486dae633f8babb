"""The phase variable: env features, the period estimate, and (sin, cos) reaching every layer."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax as E
from envdesign_jax import observation
from envdesign_jax.agents import td3 as td3_lib


def test_phase_features_hand_values():
  got = observation.phase_features(jnp.asarray(25), 0.0165, 0.33)
  phi = 2 * np.pi * 25 * 0.0165 / 0.33
  np.testing.assert_allclose(np.asarray(got), [np.sin(phi), np.cos(phi)], atol=1e-5)


def test_estimate_period_of_a_noisy_gait_trace():
  rng = np.random.default_rng(0)
  dt, period = 0.0165, 0.43
  t = np.arange(600) * dt
  trace = 0.6 * np.sin(2 * np.pi * t / period) + 0.2 * np.sin(4 * np.pi * t / period + 1.0)
  trace = trace + 0.05 * rng.normal(size=t.size)
  assert observation.estimate_period(trace, dt) == pytest.approx(period, rel=0.02)
  with pytest.raises(ValueError, match="varying signal"):
    observation.estimate_period(np.ones(100), dt)


def test_env_phase_option_appends_sin_cos_last():
  env = E.make("hopper", phase=True, phase_period=0.5)
  assert env.observation_size == 17
  p = env.default_params
  s = env.reset_state(p, jax.random.PRNGKey(0))
  np.testing.assert_allclose(np.asarray(s.obs)[-2:], [0.0, 1.0], atol=1e-7)   # phi = 0 at t = 0
  with pytest.raises(ValueError, match="phase_period must be"):
    E.make("hopper", phase=True, phase_period=0.0)


def test_phase_inputs_reach_every_layer_of_actor_and_critics():
  """With extra_dims=2 the last two obs entries are concatenated to every layer's input: each
  layer's kernel has (its input size + 2) rows, and the output moves with the phase alone even
  when every hidden unit is switched off."""
  nets = td3_lib.Networks(obs_size=7, action_size=2, hidden_sizes=(16, 16), extra_dims=2)
  actor, critic = nets.init(jax.random.PRNGKey(0))
  rows = [v["kernel"].shape[0] for _, v in sorted(actor["params"].items())]
  assert rows == [5 + 2, 16 + 2, 16 + 2]
  for q in ("q1", "q2"):
    crow = [v["kernel"].shape[0] for _, v in sorted(critic[q]["params"].items())]
    assert crow == [5 + 2 + 2, 16 + 2, 16 + 2]
  # zero every weight from the hidden units and the state: only the phase rows of the LAST layer
  # can still move the output
  def only_last_phase(params):
    p = jax.tree.map(jnp.zeros_like, params)
    last = sorted(params["params"])[-1]
    k = params["params"][last]["kernel"]
    p["params"][last]["kernel"] = p["params"][last]["kernel"].at[-2:].set(k[-2:])
    return p
  a0 = nets.actor(only_last_phase(actor), jnp.concatenate([jnp.ones(5), jnp.array([0.0, 1.0])]))
  a1 = nets.actor(only_last_phase(actor), jnp.concatenate([jnp.ones(5), jnp.array([1.0, 0.0])]))
  assert not np.allclose(np.asarray(a0), np.asarray(a1))


def test_frozen_representation_is_the_trained_actor_minus_its_output_layer():
  nets = td3_lib.Networks(obs_size=6, action_size=2, hidden_sizes=(8, 4))
  actor, _ = nets.init(jax.random.PRNGKey(1))
  phi = td3_lib.frozen_representation(nets, actor)
  x = jax.random.normal(jax.random.PRNGKey(2), (3, 6))
  p = actor["params"]
  want = np.maximum(np.maximum(np.asarray(x) @ p["Dense_0"]["kernel"] + p["Dense_0"]["bias"], 0)
                    @ p["Dense_1"]["kernel"] + p["Dense_1"]["bias"], 0)
  np.testing.assert_allclose(np.asarray(phi(x)), want, rtol=1e-5, atol=1e-6)
  # a new agent on top: its first layer reads the 4 features; no gradient reaches the trained actor
  new = td3_lib.Networks(obs_size=6, action_size=2, hidden_sizes=(16,), representation=phi)
  a2, _ = new.init(jax.random.PRNGKey(3))
  assert a2["params"]["Dense_0"]["kernel"].shape == (4, 16)
  g = jax.grad(lambda w: jnp.sum(td3_lib.frozen_representation(
      nets, {"params": {**p, "Dense_0": {**p["Dense_0"], "kernel": w}}})(x)))(p["Dense_0"]["kernel"])
  assert not np.any(np.asarray(g))

"""Phase inputs reaching every layer of the TD3 networks, and the frozen representation."""
import jax
import jax.numpy as jnp
import numpy as np

from envdesign_jax import td3 as td3_lib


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
  def features(w):
    return jnp.sum(td3_lib.frozen_representation(
        nets, {"params": {**p, "Dense_0": {**p["Dense_0"], "kernel": w}}})(x))
  g = jax.grad(features)(p["Dense_0"]["kernel"])
  assert not np.any(np.asarray(g))

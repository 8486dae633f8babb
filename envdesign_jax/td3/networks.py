"""The actor and twin critics of TD3: flax MLPs initialised like the reference's PyTorch layers.

Hook for later factors: ``extra_dims`` routes the last ``extra_dims`` observation entries (e.g.
sin/cos of a gait phase appended by the env) into EVERY layer of actor and critic; a
``representation`` function (e.g. td3.representation.frozen_representation) is applied to the
rest of the observation before the networks.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp


def _torch_uniform(bound: float):
  def init(key, shape, dtype=jnp.float32):
    return jax.random.uniform(key, shape, dtype, -bound, bound)
  return init


class Dense(nn.Module):
  """A linear layer initialised like PyTorch's nn.Linear (the TD3 reference's layers):
  weights and biases ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in))."""

  features: int

  @nn.compact
  def __call__(self, x):
    bound = 1.0 / math.sqrt(x.shape[-1])
    w = self.param("kernel", _torch_uniform(bound), (x.shape[-1], self.features))
    b = self.param("bias", _torch_uniform(bound), (self.features,))
    return x @ w + b


def _cat(x, extra):
  if extra is None:
    return x
  extra = jnp.broadcast_to(extra, x.shape[:-1] + extra.shape[-1:])
  return jnp.concatenate([x, extra], axis=-1)


class MLP(nn.Module):
  """Linear-ReLU-...-Linear; ``extra`` (if given) is concatenated to EVERY layer's input."""

  hidden_sizes: Sequence[int]
  out_size: int

  @nn.compact
  def __call__(self, x, extra=None):
    for h in self.hidden_sizes:
      x = nn.relu(Dense(h)(_cat(x, extra)))
    return Dense(self.out_size)(_cat(x, extra))


def _mask_first(params, keep):
  """``params`` of an MLP with its first layer's input rows multiplied by ``keep`` [fan_in] and
  that layer rescaled from U(+-1/sqrt(fan_in)) to U(+-1/sqrt(sum(keep)))."""
  first = params["params"]["Dense_0"]
  kept = jnp.sum(keep)     # all kept: exactly 1, whatever a backend's division and square root
  scale = jnp.where(kept == keep.shape[0], 1.0, jnp.sqrt(keep.shape[0] / kept))
  first = {"kernel": first["kernel"] * keep[:, None] * scale, "bias": first["bias"] * scale}
  return {**params, "params": {**params["params"], "Dense_0": first}}


class Networks:
  """The actor and twin critics of one config (static; holds no parameters).

  actor(params, obs [..., obs]) -> action [..., act] in [-1, 1] (tanh);
  q(critic, obs, action) -> (q1, q2) [...]; q1(...) the first critic only.
  Critic params are {"q1": ..., "q2": ...}, two independent MLPs on concat(obs, action).
  """

  def __init__(self, obs_size: int, action_size: int, hidden_sizes: Sequence[int],
               extra_dims: int = 0, representation: Callable | None = None):
    if extra_dims >= obs_size:
      raise ValueError(f"extra_dims ({extra_dims}) must be < the observation size ({obs_size})")
    self.obs_size, self.action_size, self.extra_dims = obs_size, action_size, extra_dims
    self.representation = representation
    self.actor_net = MLP(tuple(hidden_sizes), action_size)
    self.critic_net = MLP(tuple(hidden_sizes), 1)

  def features(self, obs):
    """Splits obs into (input, extra) and applies the frozen representation to the input."""
    if self.extra_dims:
      x, extra = obs[..., :-self.extra_dims], obs[..., -self.extra_dims:]
    else:
      x, extra = obs, None
    if self.representation is not None:
      x = self.representation(x)
    return x, extra

  def init(self, key, input_keep=None):
    """(actor, critic) parameters. ``input_keep`` [input size] (0/1, may be traced; no
    representation) marks the first-layer inputs a run observes: the rows of the masked ones are
    zeroed, and each first layer's weights and bias are scaled by sqrt(fan_in / fan_in kept),
    so that they are drawn from U(+-1/sqrt(fan_in kept)), as in a network without those inputs.
    Inputs that always read 0 then get no gradient, so the run trains as one without them."""
    ka, k1, k2 = jax.random.split(key, 3)
    x, extra = self.features(jnp.zeros((1, self.obs_size), jnp.float32))
    a = jnp.zeros((1, self.action_size), jnp.float32)
    actor = self.actor_net.init(ka, x, extra)
    xa = jnp.concatenate([x, a], axis=-1)
    critic = {"q1": self.critic_net.init(k1, xa, extra), "q2": self.critic_net.init(k2, xa, extra)}
    if input_keep is None:
      return actor, critic
    if self.representation is not None:
      raise ValueError("input_keep masks observation inputs, which a representation replaces")
    keep = jnp.asarray(input_keep, jnp.float32)
    if keep.shape != (x.shape[-1],):
      raise ValueError(f"input_keep must have shape ({x.shape[-1]},), got {keep.shape}")
    ones = lambda n: jnp.ones((n,), jnp.float32)
    actor = _mask_first(actor, jnp.concatenate([keep, ones(self.extra_dims)]))
    row = jnp.concatenate([keep, ones(self.action_size + self.extra_dims)])
    critic = {k: _mask_first(v, row) for k, v in critic.items()}
    return actor, critic

  def actor(self, params, obs):
    x, extra = self.features(obs)
    return jnp.tanh(self.actor_net.apply(params, x, extra))

  def q1(self, critic, obs, action):
    x, extra = self.features(obs)
    return self.critic_net.apply(critic["q1"], jnp.concatenate([x, action], -1), extra)[..., 0]

  def q(self, critic, obs, action):
    x, extra = self.features(obs)
    xa = jnp.concatenate([x, action], -1)
    return (self.critic_net.apply(critic["q1"], xa, extra)[..., 0],
            self.critic_net.apply(critic["q2"], xa, extra)[..., 0])


"""TD3's losses and updates, pure functions over pytrees: the agent state, the critic target,
the critic step and the delayed actor/target step (the program composes them, td3.program).

``agent_params`` (an AgentParams) is called ``ap`` in the short functions below.
"""
from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import optax
from flax import struct

from envdesign_jax.td3.buffer import Batch
from envdesign_jax.td3.config import AgentParams
from envdesign_jax.td3.networks import Networks

_adam = optax.scale_by_adam()  # = torch Adam (b1 0.9, b2 0.999, eps 1e-8); lr applied below


@struct.dataclass
class AgentState:
  """actor / critic params, their targets, Adam states, and the count of critic updates."""

  actor: Any
  critic: Any
  actor_target: Any
  critic_target: Any
  actor_opt: Any
  critic_opt: Any
  n_updates: jax.Array


def init_agent(nets: Networks, key, input_keep=None) -> AgentState:
  """A fresh agent: networks (``input_keep``: Networks.init's), targets, Adam states."""
  actor, critic = nets.init(key, input_keep)
  copy = lambda t: jax.tree.map(jnp.array, t)
  return AgentState(actor=actor, critic=critic, actor_target=copy(actor),
                    critic_target=copy(critic), actor_opt=_adam.init(actor),
                    critic_opt=_adam.init(critic), n_updates=jnp.zeros((), jnp.int32))


def not_done(terminated, truncated, infinite_bootstrap):
  """1 where the target bootstraps: never after a fall; after a time-limit ending only with
  infinite bootstrap."""
  end = jnp.maximum(terminated, truncated * (1.0 - infinite_bootstrap))
  return 1.0 - jnp.minimum(end, 1.0)


def td3_target(nets: Networks, ap: AgentParams, agent: AgentState, batch: Batch, noise):
  """The TD3 critic target y [B] = r + gamma * not_done * min(Q1', Q2')(s', pi'(s') + eps).

  ``noise`` [B, act] is standard normal; eps = clip(policy_noise * noise, +-noise_clip) and the
  smoothed target action is clipped to [-1, 1].
  """
  eps = jnp.clip(ap.policy_noise * noise, -ap.noise_clip, ap.noise_clip)
  a2 = jnp.clip(nets.actor(agent.actor_target, batch.next_obs) + eps, -1.0, 1.0)
  q1, q2 = nets.q(agent.critic_target, batch.next_obs, a2)
  nd = not_done(batch.terminated, batch.truncated, ap.infinite_bootstrap)
  return batch.reward + ap.discount * nd * jnp.minimum(q1, q2)


def _apply_adam(params, grads, opt, lr):
  upd, opt = _adam.update(grads, opt, params)
  return jax.tree.map(lambda p, u: p - lr * u, params, upd), opt


def critic_update(nets: Networks, ap: AgentParams, agent: AgentState, batch: Batch, key):
  """One Adam step of both critics on the TD3 target; returns (agent, critic_loss)."""
  y = jax.lax.stop_gradient(
      td3_target(nets, ap, agent, batch, jax.random.normal(key, batch.action.shape)))

  def critic_loss(critic):
    q1, q2 = nets.q(critic, batch.obs, batch.action)
    return jnp.mean((q1 - y) ** 2) + jnp.mean((q2 - y) ** 2)

  closs, g = jax.value_and_grad(critic_loss)(agent.critic)
  critic, critic_opt = _apply_adam(agent.critic, g, agent.critic_opt, ap.critic_lr)
  return agent.replace(critic=critic, critic_opt=critic_opt,
                       n_updates=agent.n_updates + 1), closs


def actor_update(nets: Networks, ap: AgentParams, agent: AgentState, batch: Batch):
  """The delayed part: one Adam step of the actor on -Q1(s, pi(s)) with the current critic,
  then the soft (tau) updates of both targets; returns (agent, actor_loss)."""
  def actor_loss(actor):
    return -jnp.mean(nets.q1(agent.critic, batch.obs, nets.actor(actor, batch.obs)))

  aloss, g = jax.value_and_grad(actor_loss)(agent.actor)
  actor, actor_opt = _apply_adam(agent.actor, g, agent.actor_opt, ap.actor_lr)
  soft = lambda t, p: jax.tree.map(lambda a, b: ap.tau * b + (1.0 - ap.tau) * a, t, p)
  return agent.replace(actor=actor, actor_opt=actor_opt,
                       actor_target=soft(agent.actor_target, actor),
                       critic_target=soft(agent.critic_target, agent.critic)), aloss


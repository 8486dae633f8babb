"""The training program stepped by env steps (TD3Config.max_repeat >= 1): each run holds its
actions for its own traced ``repeat`` (AgentParams.repeat, 1..max_repeat) env steps, so runs of
different action repeats train side by side in one program.

At every env step each run steps its env one step with the held action (env.hold_step: an
ending inside the hold freezes the state, as an env of action_repeat ``repeat`` does). A run
acts when its hold begins (actor plus noise, or uniform in the start phase) and completes its
agent step when the hold's ``repeat`` env steps are over: it stores the transition (reward
summed over the hold), resets an ended episode, makes its critic update and, every
``policy_freq`` agent steps, the actor and target update. The updates are computed at every
env step and kept by a select where a run completes its agent step (no conditional, as in
td3.program), so the program costs about what one repeat-1 program costs, whatever the
repeats.

A run of repeat k is then the same run as the static program's with an env of action_repeat k
where k x policy_freq divides start_steps and eval_every (the static program needs that): the
same keys are drawn in the same order (an agent step's batch and noise keys when it acts), the
same transitions are stored and the same updates made, and its evaluations hold actions the same
way. Otherwise the held program still evaluates every ``eval_every`` env steps (a run may be
inside an agent step then) and its start phase is ``start_steps // k`` agent steps rounded up to
whole groups of policy_freq (as the static program masks by a group's first step).

The replay buffer is sized for repeat 1 (total_steps transitions) whatever the repeats: k times
what a repeat-k run fills.
"""
from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from envdesign_jax.td3 import buffer as buffer_lib
from envdesign_jax.td3.losses import actor_update, critic_update


@struct.dataclass
class Hold:
  """A run's agent step in progress: ``pos`` env steps of it done (0: the next env step acts),
  its env-step clock, the held action, the observation it was chosen from, the batch and
  target-noise keys its update will use, and the env's hold carry (reward totals, ended)."""

  pos: jax.Array
  env_steps: jax.Array
  action: jax.Array
  obs: jax.Array
  k_batch: jax.Array
  k_noise: jax.Array
  carry: Any


def check_env(env) -> None:
  """Refuses an env the program (or a held evaluation) cannot hold actions for itself."""
  if not hasattr(env, "hold_step") or int(getattr(env, "action_repeat", 1)) != 1:
    raise ValueError(f"a held action repeat (max_repeat >= 1, run_episodes' repeat) needs an "
                     f"env of action_repeat 1 with hold_begin/hold_step/hold_end "
                     f"(LocomotionEnv); got {type(env).__name__} with action_repeat "
                     f"{getattr(env, 'action_repeat', None)}")


def eval_env_steps(episode_length: int, eval_max_steps: int | None, max_repeat: int) -> int:
  """A held evaluation's loop length in env steps: the time limit, or the agent-step cap held
  for the largest repeat if that ends sooner."""
  if eval_max_steps is None:
    return int(episode_length)
  return min(eval_max_steps * max(1, max_repeat), int(episode_length))


def condition_repeat(td3: dict, condition: dict) -> int:
  """The repeat a condition of a run record's TD3 settings (config.json's td3) trains at."""
  return int(round(float(condition.get("repeat", td3.get("repeat", 1)))))


def init_hold(env, env_state, key) -> Hold:
  zero = jnp.zeros((), jnp.int32)
  k = jnp.zeros_like(key)
  return Hold(pos=zero, env_steps=zero, action=jnp.zeros((env.action_size,), jnp.float32),
              obs=jnp.zeros_like(env_state.obs), k_batch=k, k_noise=k,
              carry=env.hold_begin(env_state))


def repeat_of(ap) -> jax.Array:
  return jnp.round(ap.repeat).astype(jnp.int32)


def keep_if(pred, old, new):
  """``old`` where ``pred`` (a bool scalar) else ``new``, leaf by leaf: a select, no branch
  (td3.program's step keeps its start-phase state so too)."""
  return jax.tree.map(lambda a, b: jnp.where(pred, a, b), old, new)


def env_step(td3, state, tp, ap):
  """One env step of one run (see the module docstring). Returns the state."""
  cfg, env, h = td3.config, td3.env, state.hold
  k = repeat_of(ap)
  n = state.agent_steps                               # the agent step in progress
  pf = cfg.policy_freq
  random = n // pf * pf < cfg.start_steps // k        # its group's first step, as td3.program
  choose = h.pos == 0
  pick = lambda new, old: jax.tree.map(lambda a, b: jnp.where(choose, a, b), new, old)
  key, k_rand, k_act, k_batch, k_noise = jax.random.split(state.key, 5)
  obs = state.env_state.obs
  a_pi = td3.nets.actor(state.agent.actor, obs)
  a_pi = jnp.clip(a_pi + ap.expl_noise * jax.random.normal(k_act, a_pi.shape), -1.0, 1.0)
  a_rand = jax.random.uniform(k_rand, a_pi.shape, jnp.float32, -1.0, 1.0)
  action = pick(jnp.where(random, a_rand, a_pi), h.action)
  key, k_batch, k_noise, obs0 = pick((key, k_batch, k_noise, obs),
                                     (state.key, h.k_batch, h.k_noise, h.obs))
  carry = pick(env.hold_begin(state.env_state), h.carry)
  tp_n = td3._params_at(tp, n * k)
  s, carry = env.hold_step(tp_n, state.env_state, action, carry)
  # the agent step is complete after its k env steps (an ending inside leaves the rest idle)
  fin = h.pos == k - 1
  end = env.hold_end(s, carry)
  done = (end.terminated + end.truncated) > 0
  buf = buffer_lib.add(state.buffer, obs0, action, end.reward, end.obs, end.terminated,
                       end.truncated, mask=fin)
  fresh = env.reset_state(tp_n, end.key)
  env_state = jax.tree.map(lambda f, e, x: jnp.where(fin, jnp.where(done, f, e), x), fresh, end,
                           s)
  ret = state.ep_return + jnp.where(fin, end.reward, 0.0)
  ended = fin & done
  st = dict(state.stats)
  st["ret_sum"] = st["ret_sum"] + jnp.where(ended, ret, 0.0)
  st["ret_count"] = st["ret_count"] + ended.astype(jnp.float32)
  # the updates, kept where this run completes an agent step past the start phase
  batch = buffer_lib.sample(buf, k_batch, cfg.batch_size)
  agent, closs = critic_update(td3.nets, ap, state.agent, batch, k_noise)
  learn = fin & ~random
  new_st = {**st, "closs_sum": st["closs_sum"] + closs, "closs_count": st["closs_count"] + 1.0}
  agent, st = keep_if(learn, (agent, new_st), (state.agent, st))
  agent2, aloss = actor_update(td3.nets, ap, agent, batch)
  new_st = {**st, "aloss_sum": st["aloss_sum"] + aloss, "aloss_count": st["aloss_count"] + 1.0}
  agent, st = keep_if(learn & ((n + 1) % pf == 0), (agent2, new_st), (agent, st))
  hold = Hold(pos=jnp.where(fin, 0, h.pos + 1), env_steps=h.env_steps + 1, action=action,
              obs=obs0, k_batch=k_batch, k_noise=k_noise, carry=carry)
  return state.replace(agent=agent, buffer=buf, env_state=env_state, key=key,
                       ep_return=jnp.where(ended, 0.0, ret),
                       agent_steps=n + fin.astype(jnp.int32), stats=st, hold=hold)

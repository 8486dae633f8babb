"""The whole TD3 training run of one seed as one pure function (the program).

``make_train`` returns ``train(key)``, a jittable function that runs an entire training run --
acting, env stepping with auto-reset, replay insertion, gradient updates and periodic
deterministic evaluation -- in ``lax.scan`` loops, so ``jax.jit(jax.vmap(train))(keys)`` trains
every seed in one program::

    env = envdesign_jax.make("hopper")
    train = make_train(TD3Config(total_steps=20_000, start_steps=2_000, eval_every=2_000), env)
    out = jax.jit(jax.vmap(train))(jax.random.split(jax.random.PRNGKey(0), 10))
    out.metrics["test_return"]          # [10 seeds, n_evals]

Conditions: ``train(key, train_params, eval_params, agent_params)`` takes the env's traced
``EnvParams`` (and the agent's traced ``AgentParams``) as arguments, so an outer vmap over them
trains several conditions in one program::

    seeds = jax.vmap(train, in_axes=(0, None, None, None))
    out = jax.jit(jax.vmap(seeds, in_axes=(None, 0, 0, 0)))(keys, train_ps, eval_ps, agent_ps)
    out.metrics["test_return"]          # [conditions, seeds, n_evals]

A run is a step-0 evaluation, then ``n_periods`` evaluation periods (``eval_every`` env steps,
then an evaluation). Inside the methods, ``tp``, ``ep`` and ``ap`` are the train env params
(or a curriculum.Scheduled: per-condition schedules), eval env params and agent params.
"""
from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

from envdesign_jax import curriculum as curriculum_lib
from envdesign_jax.env_protocol import Env
from envdesign_jax.td3 import buffer as buffer_lib
from envdesign_jax.td3 import repeat as repeat_lib
from envdesign_jax.td3.config import AgentParams, TD3Config, agent_params
from envdesign_jax.td3.losses import AgentState, actor_update, critic_update, init_agent
from envdesign_jax.td3.networks import Networks
from envdesign_jax.td3.rollout import run_episodes


@struct.dataclass
class RunnerState:
  """Everything a run carries from step to step (one seed; vmap adds leading axes).

  agent; buffer; env_state (the state to act from); key (training randomness); eval_key (the
  evaluations' own stream, so eval settings never change the training trajectory);
  ep_return [] of the current training episode; agent_steps []; stats: per-period sums
  (finished training episodes' returns and count, critic and actor losses and counts); hold:
  the agent step in progress of a program stepped by env steps (max_repeat >= 1, td3.repeat),
  else None.
  """

  agent: AgentState
  buffer: buffer_lib.Buffer
  env_state: Any
  key: jax.Array
  eval_key: jax.Array
  ep_return: jax.Array
  agent_steps: jax.Array
  stats: dict
  hold: Any = None


def _zero_stats():
  z = jnp.zeros((), jnp.float32)
  return {"ret_sum": z, "ret_count": z, "closs_sum": z, "closs_count": z, "aloss_sum": z,
          "aloss_count": z}


class TrainOutput(NamedTuple):
  """train(key)'s result: the final RunnerState and the metrics of every evaluation.

  metrics: env_steps [E] int32 and, per evaluation, test_return (mean over episodes),
  test_return_std (over episodes), test_length (mean env steps), train_return (mean return of
  the training episodes that ended since the last evaluation; NaN if none), train_episodes,
  critic_loss and actor_loss (means since the last evaluation; NaN if none) -- all [E] -- and
  every test episode's own return and length, episode_returns [E, M] and episode_lengths [E, M]
  int32 (M = eval_episodes).
  """

  state: RunnerState
  metrics: dict


class TD3:
  """The pieces of the training program for one (config, env): init, period, evaluate,
  train.

  All methods are pure and jittable; the host runner (envdesign_jax.run) jits ``init`` and
  ``run_period`` (one evaluation period) to checkpoint between periods, and ``train`` scans the
  same ``run_period`` over every period in one function.
  """

  def __init__(self, config: TD3Config, env: Env, train_params=None, eval_params=None,
               representation: Callable | None = None, curriculum=None,
               eval_early_exit: bool | None = None):
    self.config, self.env = config, env
    # evaluations: a while_loop that stops when every episode has ended, or a fixed-length
    # masked scan (same numbers); None: the loop on the CPU, the scan elsewhere (rollout.py)
    self.eval_early_exit = eval_early_exit
    # {factor: curriculum.Schedule}: training env factors as functions of the env steps so far
    self.curriculum = curriculum
    self.train_params = env.default_params if train_params is None else train_params
    plain = self.train_params
    plain = plain.params if isinstance(plain, curriculum_lib.Scheduled) else plain
    self.eval_params = plain if eval_params is None else eval_params
    self.agent_params = agent_params(config)
    self.nets = Networks(env.observation_size, env.action_size, config.hidden_sizes,
                         config.extra_dims, representation)
    self.action_repeat = ar = int(env.action_repeat)
    # held: stepped by env steps, each run's repeat traced (td3.repeat); a training step is
    # then an env step, the buffer sized for repeat 1
    self.held = config.max_repeat >= 1
    if self.held:
      repeat_lib.check_env(env)
    unit = ar * config.policy_freq
    for name in ("eval_every", "start_steps"):
      v = getattr(config, name)
      if v % unit and not self.held:
        raise ValueError(f"{name} ({v}) must be a multiple of action_repeat * policy_freq "
                         f"({ar} * {config.policy_freq} = {unit})")
    self.agent_steps = config.total_steps // ar
    self.period_steps = config.eval_every // ar
    self.start_agent_steps = config.start_steps // ar
    self.n_periods = config.total_steps // config.eval_every
    self.capacity = config.buffer_size or self.agent_steps
    self.eval_max_steps = config.eval_max_steps or max(1, -(-int(env.episode_length) // ar))
    # a held evaluation's loop in env steps: the time limit, or the agent-step cap at most
    self.eval_env_steps = repeat_lib.eval_env_steps(env.episode_length, config.eval_max_steps,
                                                    config.max_repeat)

  # -- schedule --
  def is_random(self, agent_step):
    """Whether agent step ``agent_step`` (0-based) is in the random-action start phase."""
    return agent_step < self.start_agent_steps

  # -- pieces --
  def init(self, key, train_params=None) -> RunnerState:
    """A fresh run of one seed: networks, empty buffer, first env state."""
    tp = self._params_at(self.train_params if train_params is None else train_params, 0)
    k_net, k_env, k_run, k_eval = jax.random.split(key, 4)
    return RunnerState(
        agent=init_agent(self.nets, k_net, self._input_keep(tp)),
        buffer=buffer_lib.init(self.capacity, self.env.observation_size, self.env.action_size),
        env_state=(env_state := self.env.reset_state(tp, k_env)), key=k_run, eval_key=k_eval,
        ep_return=jnp.zeros((), jnp.float32), agent_steps=jnp.zeros((), jnp.int32),
        stats=_zero_stats(),
        hold=repeat_lib.init_hold(self.env, env_state, k_run) if self.held else None)

  def _input_keep(self, tp):
    """The first-layer inputs a run observes (Networks.init's input_keep): where the env can
    switch its contact flags off (params.contact_flags), 0 on them when off; None otherwise."""
    where = getattr(self.env, "contact_slice", None)
    if where is None or self.nets.representation is not None or not hasattr(tp, "contact_flags"):
      return None
    n_in = self.env.observation_size - self.nets.extra_dims
    if where.stop > n_in:
      raise ValueError(f"extra_dims ({self.nets.extra_dims}) takes the observation's contact "
                       f"flags (entries {where.start}-{where.stop - 1} of "
                       f"{self.env.observation_size}) as extra inputs; extra_dims must name only "
                       "entries appended after them (the phase)")
    return jnp.ones((n_in,), jnp.float32).at[where].set(tp.contact_flags)

  def policy(self, agent: AgentState):
    """The deterministic policy obs [obs] -> action [act] of ``agent``."""
    return functools.partial(self.nets.actor, agent.actor)

  def evaluate(self, state: RunnerState, eval_params=None, agent_params=None):
    """M deterministic test episodes; returns (state with the eval key advanced, metrics).
    A held program's runs act every ``agent_params.repeat`` env steps."""
    ep = self.eval_params if eval_params is None else eval_params
    key, sub = jax.random.split(state.eval_key)
    held = {}
    if self.held:
      ap = self.agent_params if agent_params is None else agent_params
      held = {"repeat": repeat_lib.repeat_of(ap), "max_env_steps": self.eval_env_steps}
    ret, length = run_episodes(self.env, ep, self.policy(state.agent), sub,
                                self.config.eval_episodes, self.eval_max_steps,
                                self.eval_early_exit, **held)
    s = state.stats
    nanmean = lambda total, n: jnp.where(n > 0, total / jnp.maximum(n, 1.0), jnp.nan)
    metrics = {
        "env_steps": (state.hold.env_steps if self.held
                      else state.agent_steps * self.action_repeat),
        "test_return": jnp.mean(ret), "test_return_std": jnp.std(ret),
        "test_length": jnp.mean(length.astype(jnp.float32)),
        "train_return": nanmean(s["ret_sum"], s["ret_count"]), "train_episodes": s["ret_count"],
        "critic_loss": nanmean(s["closs_sum"], s["closs_count"]),
        "actor_loss": nanmean(s["aloss_sum"], s["aloss_count"]),
        "episode_returns": ret, "episode_lengths": length,
    }
    return state.replace(eval_key=key, stats=_zero_stats()), metrics

  def _params_at(self, tp, env_steps):
    """The train env params at ``env_steps``: the run's curriculum and a Scheduled ``tp``'s
    per-condition schedules (curriculum.Scheduled) applied."""
    return curriculum_lib.apply(curriculum_lib.params_at(tp, env_steps), self.curriculum,
                                env_steps)

  def _env_step(self, state: RunnerState, action, tp) -> RunnerState:
    tp = self._params_at(tp, state.agent_steps * self.action_repeat)
    env_state, tr = self.env.autoreset_step(tp, state.env_state, action)
    buf = buffer_lib.add(state.buffer, state.env_state.obs, action, tr.reward, tr.obs,
                         tr.terminated, tr.truncated)
    done = (tr.terminated + tr.truncated) > 0
    ret = state.ep_return + tr.reward
    s = dict(state.stats)
    s["ret_sum"] = s["ret_sum"] + jnp.where(done, ret, 0.0)
    s["ret_count"] = s["ret_count"] + done.astype(jnp.float32)
    return state.replace(buffer=buf, env_state=env_state, ep_return=jnp.where(done, 0.0, ret),
                         agent_steps=state.agent_steps + 1, stats=s)

  def _agent_step(self, state: RunnerState, random, tp, ap: AgentParams):
    """One agent step: act (uniform in the start phase, else the actor plus N(0, expl_noise)),
    step the env, store the transition, sample a batch and update the critics. ``random`` (a
    bool scalar) masks the update out in the start phase: the critic step is computed and then
    discarded by a select, so the step holds no conditional (on a GPU, a conditional on a value
    computed on the device makes the host wait for the device). Returns (state, the batch)."""
    key, k_rand, k_act, k_batch, k_noise = jax.random.split(state.key, 5)
    obs = state.env_state.obs
    a_pi = self.nets.actor(state.agent.actor, obs)
    a_pi = jnp.clip(a_pi + ap.expl_noise * jax.random.normal(k_act, a_pi.shape), -1.0, 1.0)
    a_rand = jax.random.uniform(k_rand, a_pi.shape, jnp.float32, -1.0, 1.0)
    state = self._env_step(state.replace(key=key), jnp.where(random, a_rand, a_pi), tp)
    batch = buffer_lib.sample(state.buffer, k_batch, self.config.batch_size)
    agent, closs = critic_update(self.nets, ap, state.agent, batch, k_noise)
    stats = {**state.stats, "closs_sum": state.stats["closs_sum"] + closs,
             "closs_count": state.stats["closs_count"] + 1.0}
    agent, stats = repeat_lib.keep_if(random, (state.agent, state.stats), (agent, stats))
    return state.replace(agent=agent, stats=stats), batch

  def _group(self, state: RunnerState, first_step, tp, ap: AgentParams):
    """policy_freq agent steps from agent step ``first_step``, then the delayed actor and
    target update on the last critic batch (the reference's order): a fixed pattern, the
    updates masked out in the start phase as in _agent_step."""
    random = self.is_random(first_step)
    state, batches = jax.lax.scan(lambda s, _: self._agent_step(s, random, tp, ap), state, None,
                                  length=self.config.policy_freq)
    last = jax.tree.map(lambda x: x[-1], batches)
    agent, aloss = actor_update(self.nets, ap, state.agent, last)
    stats = {**state.stats, "aloss_sum": state.stats["aloss_sum"] + aloss,
             "aloss_count": state.stats["aloss_count"] + 1.0}
    agent, stats = repeat_lib.keep_if(random, (state.agent, state.stats), (agent, stats))
    return state.replace(agent=agent, stats=stats)

  def run_period(self, state: RunnerState, period, train_params=None, eval_params=None,
                 agent_params=None):
    """Evaluation period ``period`` (int scalar >= 0, unbatched): its ``eval_every`` env steps,
    then an evaluation. Returns (state, metrics). The start phase is arithmetic on the agent
    step (see _agent_step), so one compiled program with no conditional serves every period;
    the step-0 evaluation is ``evaluate`` alone."""
    tp = self.train_params if train_params is None else train_params
    ap = self.agent_params if agent_params is None else agent_params
    if self.held:                 # every run's own agent steps, one env step at a time
      state = jax.lax.scan(lambda s, _: (repeat_lib.env_step(self, s, tp, ap), None), state,
                           None, length=self.period_steps)[0]
      return self.evaluate(state, eval_params, ap)
    pf = self.config.policy_freq
    n_groups = self.period_steps // pf
    period = jnp.asarray(period, jnp.int32)

    def body(s, g):
      return self._group(s, (period * n_groups + g) * pf, tp, ap), None

    state = jax.lax.scan(body, state, jnp.arange(n_groups, dtype=jnp.int32))[0]
    return self.evaluate(state, eval_params, ap)

  def train(self, key, train_params=None, eval_params=None, agent_params=None) -> TrainOutput:
    """The whole run of one seed: init, an evaluation at step 0, then every period."""
    state = self.init(key, train_params)
    state, first = self.evaluate(state, eval_params, agent_params)

    def body(s, period):
      return self.run_period(s, period, train_params, eval_params, agent_params)

    state, metrics = jax.lax.scan(body, state, jnp.arange(self.n_periods, dtype=jnp.int32))
    metrics = jax.tree.map(lambda a, b: jnp.concatenate([a[None], b]), first, metrics)
    return TrainOutput(state, metrics)


def make_train(config: TD3Config, env: Env, train_params=None, eval_params=None,
               representation: Callable | None = None, curriculum=None):
  """Returns ``train(key, train_params=None, eval_params=None, agent_params=None)``.

  Pure and jittable; ``jax.vmap(train)(keys)`` trains one seed per key. The env params
  default to ``env.default_params`` (eval: the train params), the agent params to the config's
  traced fields; pass them to vmap over conditions. ``curriculum`` ({factor: Schedule}, see
  envdesign_jax.curriculum) schedules training factors over env steps (evaluation params are
  not scheduled). ``train.td3`` is the TD3 program object.
  """
  td3 = TD3(config, env, train_params, eval_params, representation, curriculum)

  def train(key, train_params=None, eval_params=None, agent_params=None) -> TrainOutput:
    return td3.train(key, train_params, eval_params, agent_params)

  train.td3 = td3
  return train

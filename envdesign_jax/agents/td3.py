"""TD3 (Fujimoto et al. 2018) as the study ran it, and the whole training run as one pure function.

Networks, losses and the update are pure functions over pytrees; ``make_train`` returns
``train(key)``, a jittable function that runs an entire training run -- acting, env stepping
with auto-reset, replay insertion, gradient updates and periodic deterministic evaluation -- in
``lax.scan`` loops, so ``jax.jit(jax.vmap(train))(keys)`` trains every seed in one program::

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

Static vs traced: ``TD3Config`` fields listed in STATIC_FIELDS shape the program (one value per
compiled program); those in TRACED_FIELDS become ``AgentParams`` leaves and, like every
``EnvParams`` leaf, may differ across a vmapped batch. See TD3Config's docstring.

Hooks for later factors (not used yet): ``TD3Config.extra_dims`` routes the last ``extra_dims``
observation entries (e.g. sin/cos of a gait phase appended by the env) into EVERY layer of actor
and critic; ``make_train(..., representation=f)`` passes the rest of the observation through a
frozen function ``f`` (e.g. a pre-trained actor's hidden layers) before the networks.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Callable, NamedTuple, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
from flax import struct

from envdesign_jax import curriculum as curriculum_lib
from envdesign_jax import evaluate as evaluate_lib
from envdesign_jax.agents import buffer as buffer_lib

# ----------------------------------------------------------------------------------------------
# Configuration: static fields shape the program, traced fields become AgentParams leaves.
# ----------------------------------------------------------------------------------------------

STATIC_FIELDS = ("total_steps", "start_steps", "eval_every", "eval_episodes", "eval_max_steps",
                 "batch_size", "buffer_size", "hidden_sizes", "policy_freq", "extra_dims")
TRACED_FIELDS = ("discount", "tau", "actor_lr", "critic_lr", "expl_noise", "policy_noise",
                 "noise_clip", "infinite_bootstrap")


@dataclasses.dataclass(frozen=True)
class TD3Config:
  """Settings of a TD3 run. Defaults are the study's full-size settings.

  Static (a change recompiles; one value per program), step counts in ENV steps:
    total_steps      env steps of the run (1M in the study's figures).
    start_steps      env steps of uniform random actions before learning starts (no updates
                     then). TD3's reference code used 10k and later 25k; default 25_000.
    eval_every       env steps between evaluations (TD3 reference: 5000); one also at step 0.
    eval_episodes    deterministic test episodes per evaluation, run in parallel (10).
    eval_max_steps   cap on an evaluation episode's agent steps (None: the env's time limit).
    batch_size       100. policy_freq: critic updates per actor/target update (2).
    buffer_size      replay capacity in transitions; None = the whole run (agent steps).
    hidden_sizes     (256, 256) for actor and both critics.
    extra_dims       hook: the last ``extra_dims`` obs entries are fed to every layer (0: off).
  Traced (AgentParams leaves; may differ across a vmapped batch):
    discount 0.99, tau 0.005, actor_lr / critic_lr 1e-3 (Adam), expl_noise 0.1 (std of the
    Gaussian exploration noise; the study uses 0.2 for PD control), policy_noise 0.2 and
    noise_clip 0.5 (target policy smoothing), infinite_bootstrap: whether a time-limit ending is
    bootstrapped (target r + gamma Q(s')) instead of terminal (target r). Falls are always
    terminal. Default False (the time limit is an ending, as in the study's baseline; note
    that TD3's reference main.py bootstraps time limits, i.e. True).

  With an env that repeats actions (``action_repeat`` AR), one agent step = AR env steps and
  one gradient update per agent step; the step counts above must be multiples of
  AR * policy_freq.
  """

  total_steps: int = 1_000_000
  start_steps: int = 25_000
  eval_every: int = 5_000
  eval_episodes: int = 10
  eval_max_steps: int | None = None
  batch_size: int = 100
  buffer_size: int | None = None
  hidden_sizes: tuple[int, ...] = (256, 256)
  policy_freq: int = 2
  extra_dims: int = 0
  discount: float = 0.99
  tau: float = 0.005
  actor_lr: float = 1e-3
  critic_lr: float = 1e-3
  expl_noise: float = 0.1
  policy_noise: float = 0.2
  noise_clip: float = 0.5
  infinite_bootstrap: bool = False

  def __post_init__(self):
    object.__setattr__(self, "hidden_sizes", tuple(int(h) for h in self.hidden_sizes))
    def need(ok, what):
      if not ok:
        raise ValueError(what)
    for name in ("total_steps", "eval_every", "eval_episodes", "batch_size", "policy_freq"):
      v = getattr(self, name)
      need(isinstance(v, int) and v >= 1, f"{name} must be an int >= 1, got {v!r}")
    need(isinstance(self.start_steps, int) and 0 <= self.start_steps <= self.total_steps,
         f"start_steps must be an int in [0, total_steps={self.total_steps}], "
         f"got {self.start_steps!r}")
    need(self.total_steps % self.eval_every == 0,
         f"total_steps ({self.total_steps}) must be a multiple of eval_every ({self.eval_every})")
    need(self.buffer_size is None or (isinstance(self.buffer_size, int) and self.buffer_size >= 1),
         f"buffer_size must be None or an int >= 1, got {self.buffer_size!r}")
    need(self.eval_max_steps is None or (isinstance(self.eval_max_steps, int)
                                         and self.eval_max_steps >= 1),
         f"eval_max_steps must be None or an int >= 1, got {self.eval_max_steps!r}")
    need(len(self.hidden_sizes) >= 1 and min(self.hidden_sizes) >= 1,
         f"hidden_sizes must be one or more positive ints, got {self.hidden_sizes!r}")
    need(isinstance(self.extra_dims, int) and self.extra_dims >= 0,
         f"extra_dims must be an int >= 0, got {self.extra_dims!r}")
    for name, lo, hi in (("discount", 0.0, 1.0), ("tau", 0.0, 1.0)):
      v = getattr(self, name)
      need(math.isfinite(v) and lo <= v <= hi, f"{name} must be in [{lo}, {hi}], got {v!r}")
    for name in ("actor_lr", "critic_lr", "expl_noise", "policy_noise", "noise_clip"):
      v = getattr(self, name)
      need(math.isfinite(v) and v >= 0, f"{name} must be a finite number >= 0, got {v!r}")

  def to_dict(self) -> dict:
    d = dataclasses.asdict(self)
    d["hidden_sizes"] = list(self.hidden_sizes)
    return d

  @classmethod
  def from_dict(cls, d: dict) -> "TD3Config":
    return cls(**{k: (tuple(v) if k == "hidden_sizes" else v) for k, v in d.items()})


@struct.dataclass
class AgentParams:
  """The traced agent settings (float32 scalars; a batch of them trains several settings)."""

  discount: jax.Array
  tau: jax.Array
  actor_lr: jax.Array
  critic_lr: jax.Array
  expl_noise: jax.Array
  policy_noise: jax.Array
  noise_clip: jax.Array
  infinite_bootstrap: jax.Array  # 1.0 = bootstrap through time-limit endings


def agent_params(config: TD3Config, **overrides) -> AgentParams:
  """AgentParams from a config's traced fields. ``overrides`` may give arrays (a batch of
  settings); every leaf is then broadcast to their common shape, ready for vmap."""
  vals = {k: getattr(config, k) for k in TRACED_FIELDS}
  unknown = set(overrides) - set(TRACED_FIELDS)
  if unknown:
    raise ValueError(f"unknown agent parameter(s) {sorted(unknown)}; traced: {TRACED_FIELDS}")
  vals.update(overrides)
  vals = {k: jnp.asarray(v, jnp.float32) for k, v in vals.items()}
  shape = jnp.broadcast_shapes(*(v.shape for v in vals.values()))
  return AgentParams(**{k: jnp.broadcast_to(v, shape) for k, v in vals.items()})


# ----------------------------------------------------------------------------------------------
# Networks
# ----------------------------------------------------------------------------------------------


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

  def init(self, key):
    ka, k1, k2 = jax.random.split(key, 3)
    x, extra = self.features(jnp.zeros((1, self.obs_size), jnp.float32))
    a = jnp.zeros((1, self.action_size), jnp.float32)
    actor = self.actor_net.init(ka, x, extra)
    xa = jnp.concatenate([x, a], axis=-1)
    critic = {"q1": self.critic_net.init(k1, xa, extra), "q2": self.critic_net.init(k2, xa, extra)}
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


# ----------------------------------------------------------------------------------------------
# Losses and the update
# ----------------------------------------------------------------------------------------------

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


def init_agent(nets: Networks, key) -> AgentState:
  actor, critic = nets.init(key)
  copy = lambda t: jax.tree.map(jnp.array, t)
  return AgentState(actor=actor, critic=critic, actor_target=copy(actor),
                    critic_target=copy(critic), actor_opt=_adam.init(actor),
                    critic_opt=_adam.init(critic), n_updates=jnp.zeros((), jnp.int32))


def not_done(terminated, truncated, infinite_bootstrap):
  """1 where the target bootstraps: never after a fall; after a time-limit ending only with
  infinite bootstrap."""
  end = jnp.maximum(terminated, truncated * (1.0 - infinite_bootstrap))
  return 1.0 - jnp.minimum(end, 1.0)


def td3_target(nets: Networks, ap: AgentParams, agent: AgentState, batch, noise):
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


def critic_update(nets: Networks, ap: AgentParams, agent: AgentState, batch, key):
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


def actor_update(nets: Networks, ap: AgentParams, agent: AgentState, batch):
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


def update(nets: Networks, ap: AgentParams, agent: AgentState, batch, key, update_actor: bool):
  """One TD3 gradient iteration (the reference ``train()``): a critic step and, with
  ``update_actor`` (static), the actor step on the updated critic and the target updates.
  Returns (agent, critic_loss, actor_loss) (actor_loss NaN when not updated)."""
  agent, closs = critic_update(nets, ap, agent, batch, key)
  if not update_actor:
    return agent, closs, jnp.full((), jnp.nan)
  agent, aloss = actor_update(nets, ap, agent, batch)
  return agent, closs, aloss


# ----------------------------------------------------------------------------------------------
# The training program
# ----------------------------------------------------------------------------------------------


@struct.dataclass
class RunnerState:
  """Everything a run carries from step to step (one seed; vmap adds leading axes).

  agent; buffer; env_state (the state to act from); key (training randomness); eval_key (the
  evaluations' own stream, so eval settings never change the training trajectory);
  ep_return [] of the current training episode; agent_steps []; stats: per-chunk sums
  (finished training episodes' returns and count, critic and actor losses and counts).
  """

  agent: AgentState
  buffer: buffer_lib.Buffer
  env_state: Any
  key: jax.Array
  eval_key: jax.Array
  ep_return: jax.Array
  agent_steps: jax.Array
  stats: dict


def _zero_stats():
  z = jnp.zeros((), jnp.float32)
  return {"ret_sum": z, "ret_count": z, "closs_sum": z, "closs_count": z, "aloss_sum": z,
          "aloss_count": z}


class TrainOutput(NamedTuple):
  """train(key)'s result: the final RunnerState and the metrics of every evaluation.

  metrics: env_steps [E] int32 and, per evaluation, test_return (mean over episodes),
  test_return_std (over episodes), test_length (mean env steps), train_return (mean return of
  the training episodes that ended since the last evaluation; NaN if none), train_episodes,
  critic_loss and actor_loss (means since the last evaluation; NaN if none) -- all [E].
  """

  state: RunnerState
  metrics: dict


def env_action_repeat(env) -> int:
  """The env steps one agent step takes (the env's action_repeat factor, static; 1 if none)."""
  cfg = getattr(env, "config", None)
  ar = getattr(cfg, "action_repeat", None) if cfg is not None else None
  if ar is None:
    ar = getattr(env, "action_repeat", 1)
  return int(ar)


def env_time_limit(env) -> int:
  """The env's time limit in env steps (1000 if the env does not say)."""
  cfg = getattr(env, "config", None)
  for obj in (cfg, env):
    n = getattr(obj, "episode_length", None) if obj is not None else None
    if n is not None:
      return int(n)
  return 1000


class TD3:
  """The pieces of the training program for one (config, env): init, chunk, evaluate, train.

  All methods are pure and jittable; the host runner (agents/runner.py) jits ``init`` and
  ``run_chunk`` (one evaluation period) to checkpoint between periods, and ``train`` scans the
  same ``run_chunk`` over every period in one function.
  """

  def __init__(self, config: TD3Config, env, train_params=None, eval_params=None,
               representation: Callable | None = None, curriculum=None):
    self.config, self.env = config, env
    # {factor: curriculum.Schedule}: training env factors as functions of the env steps so far
    self.curriculum = curriculum
    self.train_params = env.default_params if train_params is None else train_params
    self.eval_params = self.train_params if eval_params is None else eval_params
    self.agent_params = agent_params(config)
    self.nets = Networks(env.observation_size, env.action_size, config.hidden_sizes,
                         config.extra_dims, representation)
    self.action_repeat = ar = env_action_repeat(env)
    unit = ar * config.policy_freq
    for name in ("eval_every", "start_steps"):
      v = getattr(config, name)
      if v % unit:
        raise ValueError(f"{name} ({v}) must be a multiple of action_repeat * policy_freq "
                         f"({ar} * {config.policy_freq} = {unit})")
    self.agent_steps = config.total_steps // ar
    self.chunk_steps = config.eval_every // ar
    self.start_agent_steps = config.start_steps // ar
    self.n_chunks = config.total_steps // config.eval_every
    self.capacity = config.buffer_size or self.agent_steps
    self.eval_max_steps = config.eval_max_steps or max(1, -(-env_time_limit(env) // ar))

  # -- schedule --
  def is_random(self, agent_step):
    """Whether agent step ``agent_step`` (0-based) is in the random-action start phase."""
    return agent_step < self.start_agent_steps

  # -- pieces --
  def init(self, key, train_params=None) -> RunnerState:
    """A fresh run of one seed: networks, empty buffer, first env state."""
    tp = self.train_params if train_params is None else train_params
    k_net, k_env, k_run, k_eval = jax.random.split(key, 4)
    return RunnerState(
        agent=init_agent(self.nets, k_net),
        buffer=buffer_lib.init(self.capacity, self.env.observation_size, self.env.action_size),
        env_state=self.env.reset_state(tp, k_env), key=k_run, eval_key=k_eval,
        ep_return=jnp.zeros((), jnp.float32), agent_steps=jnp.zeros((), jnp.int32),
        stats=_zero_stats())

  def policy(self, agent: AgentState):
    """The deterministic policy obs [obs] -> action [act] of ``agent``."""
    return functools.partial(self.nets.actor, agent.actor)

  def evaluate(self, state: RunnerState, eval_params=None):
    """M deterministic test episodes; returns (state with the eval key advanced, metrics)."""
    ep = self.eval_params if eval_params is None else eval_params
    key, sub = jax.random.split(state.eval_key)
    ret, length = evaluate_lib.run_episodes(self.env, ep, self.policy(state.agent), sub,
                                            self.config.eval_episodes, self.eval_max_steps)
    s = state.stats
    nanmean = lambda total, n: jnp.where(n > 0, total / jnp.maximum(n, 1.0), jnp.nan)
    metrics = {
        "env_steps": state.agent_steps * self.action_repeat,
        "test_return": jnp.mean(ret), "test_return_std": jnp.std(ret),
        "test_length": jnp.mean(length.astype(jnp.float32)),
        "train_return": nanmean(s["ret_sum"], s["ret_count"]), "train_episodes": s["ret_count"],
        "critic_loss": nanmean(s["closs_sum"], s["closs_count"]),
        "actor_loss": nanmean(s["aloss_sum"], s["aloss_count"]),
    }
    return state.replace(eval_key=key, stats=_zero_stats()), metrics

  def _env_step(self, state: RunnerState, action, tp) -> RunnerState:
    tp = curriculum_lib.apply(tp, self.curriculum, state.agent_steps * self.action_repeat)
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
    step the env, store the transition, and -- outside the start phase -- sample a batch and
    update the critics. ``random`` must be unbatched so lax.cond stays a branch under vmap.
    Returns (state, the batch of this step's critic update)."""
    key, k_rand, k_act, k_batch, k_noise = jax.random.split(state.key, 5)
    obs = state.env_state.obs
    a_pi = self.nets.actor(state.agent.actor, obs)
    a_pi = jnp.clip(a_pi + ap.expl_noise * jax.random.normal(k_act, a_pi.shape), -1.0, 1.0)
    a_rand = jax.random.uniform(k_rand, a_pi.shape, jnp.float32, -1.0, 1.0)
    state = self._env_step(state.replace(key=key), jnp.where(random, a_rand, a_pi), tp)
    # The batch is drawn outside the branch so that lax.cond never carries the buffer.
    batch = buffer_lib.sample(state.buffer, k_batch, self.config.batch_size)

    def learn(agent, stats):
      agent, closs = critic_update(self.nets, ap, agent, batch, k_noise)
      return agent, {**stats, "closs_sum": stats["closs_sum"] + closs,
                     "closs_count": stats["closs_count"] + 1.0}

    agent, stats = jax.lax.cond(random, lambda a, s: (a, s), learn, state.agent, state.stats)
    return state.replace(agent=agent, stats=stats), batch

  def _group(self, state: RunnerState, first_step, tp, ap: AgentParams):
    """policy_freq agent steps from agent step ``first_step``, then (outside the start phase)
    the delayed actor and target update on the last critic batch: the reference's order."""
    random = self.is_random(first_step)
    state, batches = jax.lax.scan(lambda s, _: self._agent_step(s, random, tp, ap), state, None,
                                  length=self.config.policy_freq)
    last = jax.tree.map(lambda x: x[-1], batches)

    def delayed(agent, stats):
      agent, aloss = actor_update(self.nets, ap, agent, last)
      return agent, {**stats, "aloss_sum": stats["aloss_sum"] + aloss,
                     "aloss_count": stats["aloss_count"] + 1.0}

    agent, stats = jax.lax.cond(random, lambda a, s: (a, s), delayed, state.agent, state.stats)
    return state.replace(agent=agent, stats=stats)

  def run_chunk(self, state: RunnerState, chunk, train_params=None, eval_params=None,
                agent_params=None):
    """Evaluation period ``chunk`` (int scalar, unbatched): its ``eval_every`` env steps, then an
    evaluation; ``chunk = -1`` only evaluates (the step-0 evaluation). Returns (state, metrics).

    One compiled program serves every period: the start phase and the period -1 are lax.cond
    branches on the unbatched period index, so vmap over seeds or conditions keeps them real
    branches (no wasted updates) -- pass ``chunk`` with in_axes=None.
    """
    tp = self.train_params if train_params is None else train_params
    ap = self.agent_params if agent_params is None else agent_params
    pf = self.config.policy_freq
    n_groups = self.chunk_steps // pf
    chunk = jnp.asarray(chunk, jnp.int32)

    def train_period(state):
      def body(s, g):
        return self._group(s, (chunk * n_groups + g) * pf, tp, ap), None
      return jax.lax.scan(body, state, jnp.arange(n_groups, dtype=jnp.int32))[0]

    state = jax.lax.cond(chunk >= 0, train_period, lambda s: s, state)
    return self.evaluate(state, eval_params)

  def train(self, key, train_params=None, eval_params=None, agent_params=None) -> TrainOutput:
    """The whole run of one seed: init, an evaluation at step 0, then every period."""
    state = self.init(key, train_params)

    def body(s, c):
      return self.run_chunk(s, c, train_params, eval_params, agent_params)

    state, metrics = jax.lax.scan(body, state, jnp.arange(-1, self.n_chunks, dtype=jnp.int32))
    return TrainOutput(state, metrics)


def make_train(config: TD3Config, env, train_params=None, eval_params=None,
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


def frozen_representation(nets: Networks, actor_params) -> Callable:
  """The study's pre-trained representation: a trained actor without its output layer, frozen.

  Returns ``phi(x) -> [..., hidden_sizes[-1]]``, the actor's last hidden layer (ReLU) with the
  trained weights held as constants behind ``stop_gradient``; pass it as
  ``make_train(..., representation=phi)`` to give a new agent phi(obs) as its state. The
  trained actor must have no extra (phase) inputs.
  """
  if nets.extra_dims or nets.representation is not None:
    raise ValueError("frozen_representation needs a plain actor (extra_dims=0, no representation)")
  layers = actor_params["params"]
  names = sorted(layers, key=lambda n: int(n.split("_")[-1]))[:-1]   # drop the output layer
  weights = [(jnp.asarray(layers[n]["kernel"]), jnp.asarray(layers[n]["bias"])) for n in names]

  def phi(x):
    for w, b in weights:
      x = jax.nn.relu(x @ jax.lax.stop_gradient(w) + jax.lax.stop_gradient(b))
    return x

  return phi

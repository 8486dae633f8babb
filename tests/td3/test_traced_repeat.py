"""Action repeat as a traced per-run count (TD3Config.max_repeat, AgentParams.repeat): a program
stepped by env steps in which each run holds its actions for its own repeat. The references are
the static programs, one per repeat, on envs of that action_repeat: the held program must store
the same transitions, make the same updates and evaluate the same way."""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax as E
from envdesign_jax.td3 import TD3, TD3Config, agent_params, make_train, run_episodes
from tests.helpers.toy_envs import PointMass

# step counts that are multiples of 3 * policy_freq, so that the static AR = 3 program exists
CFG = TD3Config(total_steps=120, start_steps=96, eval_every=24, eval_episodes=2, batch_size=16,
                hidden_sizes=(16, 16), eval_max_steps=10)
REPEATS = (1, 3, 7)          # 7 divides none of the step counts: a run inside its agent step
KEYS = jax.random.split(jax.random.PRNGKey(0), 2)


def _static(k):
  return jax.jit(jax.vmap(make_train(CFG, E.make("hopper", action_repeat=k))))(KEYS)


@pytest.fixture(scope="module")
def runs():
  """The static AR = 3 program, and the held program of REPEATS (each program compiles for
  about 2.5 minutes on 2 CPU cores; the static AR = 1 program is compiled by the slow test)."""
  static = {3: _static(3)}
  held_cfg = dataclasses.replace(CFG, max_repeat=max(REPEATS))
  train = make_train(held_cfg, E.make("hopper"))
  ap = agent_params(held_cfg, repeat=jnp.asarray(REPEATS, jnp.float32))
  over = jax.vmap(jax.vmap(train, in_axes=(0, None, None, None)), in_axes=(None, None, None, 0))
  held = jax.jit(over)(KEYS, None, None, ap)
  return static, held


def _row(tree, i):
  return jax.tree.map(lambda x: np.asarray(x)[i], tree)


def test_a_repeat_of_the_held_program_is_the_static_program_of_that_action_repeat(runs):
  static, held = runs
  _compare(static[3], _row(held, 1), 3)


@pytest.mark.slow
def test_repeat_1_of_the_held_program_is_the_plain_program(runs):
  _compare(_static(1), _row(runs[1], 0), 1)


def _compare(a, b, k):
  n = int(a.state.agent_steps[0])
  assert n == CFG.total_steps // k
  np.testing.assert_array_equal(b.state.agent_steps, a.state.agent_steps)
  np.testing.assert_array_equal(b.state.buffer.size, a.state.buffer.size)
  np.testing.assert_array_equal(b.metrics["env_steps"], a.metrics["env_steps"])
  # the start phase (start_steps // k agent steps) draws the same keys and stores the same
  # transitions, bit for bit: the same env steps, rewards summed over the repeat, endings
  start = CFG.start_steps // k
  for f in ("obs", "action", "reward", "next_obs", "terminated", "truncated"):
    np.testing.assert_array_equal(np.asarray(getattr(b.state.buffer, f))[:, :start],
                                  np.asarray(getattr(a.state.buffer, f))[:, :start], err_msg=f)
  # then the same updates: equal up to float rounding (the programs are fused differently);
  # one update too many or too few, or another batch, moves the actor by ~1e-3
  for x, y in zip(jax.tree.leaves(b.state.agent), jax.tree.leaves(a.state.agent)):
    np.testing.assert_allclose(x, y, rtol=0, atol=2e-5)
  for f in ("obs", "action", "reward"):
    np.testing.assert_allclose(np.asarray(getattr(b.state.buffer, f))[:, :n],
                               np.asarray(getattr(a.state.buffer, f))[:, :n], rtol=0, atol=1e-3)
  for m in ("test_return", "test_length", "train_episodes"):
    np.testing.assert_allclose(b.metrics[m], a.metrics[m], rtol=1e-4, atol=1e-4, err_msg=m)
  for m in ("critic_loss", "actor_loss"):
    np.testing.assert_allclose(b.metrics[m], a.metrics[m], rtol=1e-3, atol=1e-6, err_msg=m)


def test_a_repeat_that_divides_nothing_keeps_the_env_step_clock(runs):
  _, held = runs
  b = _row(held, 2)
  k, total = REPEATS[2], CFG.total_steps
  # evaluations every eval_every env steps, whatever the repeat
  np.testing.assert_array_equal(b.metrics["env_steps"][0], np.arange(0, total + 1, CFG.eval_every))
  np.testing.assert_array_equal(b.state.agent_steps, total // k)         # 17 agent steps
  np.testing.assert_array_equal(b.state.buffer.size, total // k)         # one transition each
  np.testing.assert_array_equal(b.state.hold.pos, total % k)             # 1 env step into the 18th
  np.testing.assert_array_equal(b.state.hold.env_steps, total)
  # 17 agent steps, all in the start phase (96 // 7 = 13 agent steps, in whole groups of 2: the
  # group of steps 12 and 13 starts at 12 < 13): 2 groups learn, 4 critic updates, 2 actor
  assert np.all(np.isnan(b.metrics["critic_loss"][:, :4]))
  assert np.all(np.isfinite(b.metrics["critic_loss"][:, -1]))


def test_held_evaluations_equal_an_env_that_repeats_actions():
  """The test episodes of a held program against run_episodes on an env of action_repeat k
  (here to the time limit, not the agent-step cap of the programs above): the same lengths
  and the same returns up to float rounding (the two loops fuse the policy and the reward sums
  differently; a step too many or too few, or an ending missed, moves a return by ~1)."""
  w = jax.random.normal(jax.random.PRNGKey(3), (15, 3)) * 0.5
  policy = lambda o: jnp.tanh(o @ w)
  key = jax.random.PRNGKey(0)
  plain = E.make("hopper")
  for k in (3,):
    env = E.make("hopper", action_repeat=k)
    steps = -(-1000 // k)
    want = jax.jit(lambda kk, env=env, steps=steps: run_episodes(
        env, env.default_params, policy, kk, 4, steps))(key)
    got = jax.jit(lambda kk, k=k, steps=steps: run_episodes(
        plain, plain.default_params, policy, kk, 4, steps, repeat=k, max_env_steps=1000))(key)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-4)
    np.testing.assert_array_equal(got[1], want[1])
    assert np.any(np.asarray(want[1]) % k)        # an episode ended inside a hold


def test_repeat_needs_a_held_program_and_an_integer_within_its_max():
  with pytest.raises(ValueError, match=r"repeat \(2\) must be <= max_repeat \(0\)"):
    TD3Config(repeat=2)
  with pytest.raises(ValueError, match=r"repeat must be an integer >= 1"):
    TD3Config(max_repeat=4, repeat=2.5)
  with pytest.raises(ValueError, match=r"max_repeat must be an int >= 0, got -1"):
    TD3Config(max_repeat=-1)
  cfg = TD3Config(max_repeat=4)
  with pytest.raises(ValueError, match=r"repeat must be <= max_repeat \(4\) of this program, "
                                       r"got \[2.0, 5.0\]"):
    agent_params(cfg, repeat=jnp.asarray([2.0, 5.0]))


def test_a_held_program_refuses_an_env_that_repeats_or_cannot_hold():
  cfg = dataclasses.replace(CFG, max_repeat=4)
  with pytest.raises(ValueError, match=r"needs an env of action_repeat 1 .* got LocomotionEnv "
                                       r"with action_repeat 2"):
    TD3(cfg, E.make("hopper", action_repeat=2))
  with pytest.raises(ValueError, match=r"got PointMass with action_repeat 1"):
    TD3(cfg, PointMass())

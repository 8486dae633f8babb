"""The Humanoid under saturated actions (PARITY.md note I): each joint's motor at +-1, the sign
drawn afresh every 4 env steps (how a TD3 actor with tanh outputs acts, and what it holds under
action repeat), from the reset distribution, for 40 env steps whatever the robot does (falls
included). The ORIGINAL's joint speeds stay under about 100 rad/s; the port's must stay within
twice the original's largest. With one Newton iteration per substep (the port before note I)
the port's did not: joints reached 1e3-1e10 rad/s within a few steps and the rewards -1e14."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from envdesign_jax.env import make
from envdesign_jax.parity import bridge

pytestmark = pytest.mark.parity

EPISODES, STEPS, HOLD = 16, 40, 4


def _actions(n_act):
  """[EPISODES, STEPS, n_act] signs, each held HOLD env steps."""
  rng = np.random.default_rng(1)
  signs = np.sign(rng.normal(size=(EPISODES, STEPS // HOLD, n_act)))
  return np.repeat(signs, HOLD, axis=1).astype(np.float32)


def _bullet_max_speed(actions):
  env = bridge.load_original("humanoid", seed=0)
  speeds = []
  for ep in actions:
    bridge.reset(env)
    for a in ep:
      bridge.step(env, a)
      speeds.append(np.max(np.abs(bridge.get_state(env).qd)))
  env.close()
  return float(np.max(speeds))


def _port_max_speed(env, actions):
  """Largest |joint speed| (Bullet's qd: MuJoCo's v / |u| on the unnormalised axes) of the port's
  physics under ``actions``, every env step of every episode; inf if any value is not finite."""
  m, p = env.model, env.default_params
  dof, norm = jnp.asarray(m.act_dof), jnp.asarray(m.act_axis_norm)
  s = jax.vmap(env.reset_state, (None, 0))(p, jax.random.split(jax.random.PRNGKey(0), EPISODES))

  @jax.jit
  def run(data, acts):
    def body(d, a):
      d, _ = jax.vmap(env.physics, (None, 0, 0))(p, d, a)
      return d, jnp.max(jnp.abs(d.qvel[:, dof] / norm), axis=-1)
    return jax.lax.scan(body, data, jnp.swapaxes(acts, 0, 1))[1]

  speed = np.asarray(run(s.data, jnp.asarray(actions)))
  return float(np.max(speed)) if np.all(np.isfinite(speed)) else float("inf")


def test_humanoid_joint_speeds_stay_bounded_under_saturated_actions():
  env = make("humanoid")
  actions = _actions(env.action_size)
  bullet = _bullet_max_speed(actions)
  port = _port_max_speed(env, actions)
  assert 30.0 < bullet < 200.0, bullet   # the original's own scale (about 100 rad/s)
  assert port < 2.0 * bullet, (port, bullet)

"""The originals' reward terms and alive rules (reward.py), by hand values in float64."""
import jax.numpy as jnp
import numpy as np

import envdesign_jax as E
from envdesign_jax import reward


def test_alive_rules_hand_values():
  spec = E.get_robot("hopper")
  assert bool(reward.is_alive(spec, 1.0, 0.5, jnp.zeros(1)))
  assert not bool(reward.is_alive(spec, 0.79, 0.0, jnp.zeros(1)))
  assert not bool(reward.is_alive(spec, 1.0, -1.01, jnp.zeros(1)))
  ant = E.get_robot("ant")
  assert bool(reward.is_alive(ant, 0.27, 3.0, jnp.zeros(4)))
  assert not bool(reward.is_alive(ant, 0.25, 0.0, jnp.zeros(4)))
  hum = E.get_robot("humanoid")
  assert bool(reward.is_alive(hum, 0.79, 0.0, jnp.zeros(2)))
  assert not bool(reward.is_alive(hum, 0.77, 0.0, jnp.zeros(2)))
  hc = E.get_robot("halfcheetah")
  assert bool(reward.is_alive(hc, 0.0, 0.9, jnp.array([1., 0, 0, 1, 0, 0])))   # feet may touch
  for i in (1, 2, 4, 5):
    assert not bool(reward.is_alive(hc, 0.0, 0.0, jnp.zeros(6).at[i].set(1.0)))
  assert not bool(reward.is_alive(hc, 0.0, 1.2, jnp.zeros(6)))


def test_progress_is_potential_difference_float64():
  dt = 0.0165
  a, b = np.array([0.3, -0.02]), np.array([0.33, -0.01])
  pot = lambda p: -np.hypot(1000 - p[0], 0 - p[1]) / dt
  want = pot(b) - pot(a)
  got = float(reward.progress(jnp.asarray(a, jnp.float32), jnp.asarray(b, jnp.float32), dt))
  assert abs(got - want) < 1e-4 * max(1, abs(want))


def test_electricity_and_joint_limit_costs_hand_values():
  a = jnp.array([1.0, -0.5, 2.0])
  speed = jnp.array([0.1, 0.2, -0.3])
  want = -2.0 * np.mean([0.1, 0.1, 0.6]) - 0.1 * np.mean([1.0, 0.25, 4.0])
  assert abs(float(reward.electricity(a, speed, 1.0)) - want) < 1e-6
  assert abs(float(reward.electricity(a, speed, 4.25)) - 4.25 * want) < 1e-5
  assert abs(float(reward.joints_at_limit(jnp.array([0.995, -1.2, 0.5]))) + 0.2) < 1e-7

"""The observation's pure functions (observation.py): Bullet's Euler angles, the phase variable and
the period estimate."""
import jax.numpy as jnp
import numpy as np
import pytest

from envdesign_jax import observation


def test_euler_matches_bullet_formula_float64():
  """pybullet.getEulerFromQuaternion's formulas, recomputed in float64 from a quaternion."""
  rng = np.random.default_rng(0)
  for _ in range(20):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    roll = np.arctan2(2 * (y * z + w * x), w * w - x * x - y * y + z * z)
    pitch = np.arcsin(np.clip(-2 * (x * z - w * y), -1, 1))
    yaw = np.arctan2(2 * (x * y + w * z), w * w + x * x - y * y - z * z)
    mat = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    got = observation.euler_from_matrix(jnp.asarray(mat, jnp.float32))
    np.testing.assert_allclose(np.array(got), [roll, pitch, yaw], atol=2e-5)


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


def test_estimate_period_needs_two_cycles():
  """A trace holding 1.4 or 1.9 cycles (a slow drift, as a half-trained policy's joint gives)
  has no period; 2.5 and 3 cycles of the same wave give it back."""
  dt = 0.0165
  t = np.arange(1000) * dt
  slow = np.sin(2 * np.pi * t / (t[-1] / 1.4))
  with pytest.raises(ValueError, match="half the trace"):
    observation.estimate_period(slow, dt)
  with pytest.raises(ValueError, match="half the trace"):
    observation.estimate_period(np.sin(2 * np.pi * t / (t.size * dt / 1.9)), dt)
  for cycles in (2.5, 3.0):
    period = t.size * dt / cycles
    assert observation.estimate_period(np.sin(2 * np.pi * t / period), dt) == \
        pytest.approx(period, rel=0.02)

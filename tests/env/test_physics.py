"""The env's physics (env/physics.py): PD control's torques and costs."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envdesign_jax as E


def test_pd_torques_follow_the_formula_and_the_clip():
  """control='pd', one substep: the motor torque is L clip(kp (target - q) - kd qdot, -1, 1),
  target = lo + (a + 1)/2 (hi - lo), recomputed from the state (float64 hand computation)."""
  env = E.make("hopper", control="pd", substeps=1, pd_kp=5.0, pd_kd=0.5)
  p = env.default_params
  s = env.reset_state(p, jax.random.PRNGKey(15))
  m = env.model
  qvel = s.data.qvel.at[m.act_dof].set(jnp.array([2.0, -1.0, 0.5]))
  s = s.replace(data=s.data.replace(qvel=qvel))
  a = np.array([0.9, -0.95, 0.0])
  s1 = jax.jit(env.step_state)(p, s, jnp.asarray(a, jnp.float32))
  q0 = np.asarray(s.data.qpos, np.float64)[m.act_qpos]
  qd0 = np.asarray(qvel, np.float64)[m.act_dof]
  lo, hi = m.act_lo.astype(np.float64), m.act_hi.astype(np.float64)
  target = lo + (a + 1) / 2 * (hi - lo)
  frac = np.clip(5.0 * (target - q0) - 0.5 * qd0, -1, 1)
  assert np.any(np.abs(frac) == 1) and np.any(np.abs(frac) < 1), "exercise both the clip and not"
  np.testing.assert_allclose(np.asarray(s1.data.actuator_force), frac, rtol=1e-5, atol=1e-6)
  np.testing.assert_allclose(np.asarray(s1.data.qfrc_actuator)[m.act_dof], 75.0 * frac, rtol=1e-5,
                             atol=1e-3)   # N m: the gear is the torque limit
  # the electricity cost uses the torque fraction in place of the action
  want = -2.0 * np.mean(np.abs(frac * 0.1 * qd0)) - 0.1 * np.mean(frac ** 2)
  assert float(s1.info["electricity"]) == pytest.approx(want, rel=1e-4, abs=1e-6)

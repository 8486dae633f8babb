"""Foot-contact flags at Bullet's per-link distance (issue 11): env/model.py and env/readings.py.

The assets give each foot geom margin = gap = d (Bullet's contact breaking threshold of the link,
tools/build_assets); the env flags a foot whose floor contact is closer than d and hands MJX
margin - gap = 0 and gap 0, so the physics is that of the assets before the flag distances.
"""
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import envdesign_jax as E
from envdesign_jax.env.model import load_model
from envdesign_jax.robots import ROBOTS

# measured in the originals by tools/measure_contact_flags.py (static 0.1 mm scan), mm
BULLET_FLAG_MM = {
    "hopper": {"foot": 6.543},
    "walker2d": {"foot": 4.899, "foot_left": 4.899},
    "halfcheetah": {"ffoot": 4.989, "fshin": 6.239, "fthigh": 7.272, "bfoot": 5.521,
                    "bshin": 7.904, "bthigh": 8.085},
    "ant": {"front_left_foot": 9.364, "front_right_foot": 9.364, "left_back_foot": 9.364,
            "right_back_foot": 9.364},
    "humanoid": {"right_foot": 4.598, "left_foot": 4.598},
}


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_flag_distance_per_foot_is_bullets(robot):
  m = load_model(robot)
  want = BULLET_FLAG_MM[robot]
  assert list(want) == list(ROBOTS[robot].feet)
  for i, foot in enumerate(want):
    d = m.geom_flag_dist[m.foot_of_geom[:, i]]
    assert d.size and np.all(np.abs(d * 1e3 - want[foot]) < 1e-3), (foot, d)
  # only foot geoms carry a flag distance
  others = ~np.any(m.foot_of_geom, axis=1)
  assert np.all(m.geom_flag_dist[others] == 0.0)


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_mjx_gets_margin_minus_gap_so_the_physics_is_unchanged(robot):
  """MJX's JAX collision driver ignores gap: the model it is handed has margin 0 and gap 0 on
  every geom, exactly the assets' physics before the flag distances (margin 0 everywhere)."""
  m = load_model(robot)
  assert np.all(np.asarray(m.mx.geom_margin) == 0.0)
  assert np.all(np.asarray(m.mx.geom_gap) == 0.0)
  assert np.any(m.mj.geom_margin > 0)        # the asset itself keeps d (MuJoCo's meaning)
  np.testing.assert_array_equal(m.mj.geom_margin, m.mj.geom_gap)


def test_hopper_foot_flag_switches_at_d_above_the_floor():
  """The Hopper frozen at heights around its flag distance: flagged below d, not above."""
  env = E.make("hopper")
  m = env.model
  d = float(m.geom_flag_dist[m.foot_of_geom[:, 0]].max())
  foot = int(np.flatnonzero(m.foot_of_geom[:, 0])[0])
  mj_d = mujoco.MjData(m.mj)
  mujoco.mj_forward(m.mj, mj_d)
  # lowest point of the (horizontal) foot capsule at q = 0
  low = mj_d.geom_xpos[foot, 2] - m.mj.geom_size[foot, 0]
  rootz = mujoco.mj_name2id(m.mj, mujoco.mjtObj.mjOBJ_JOINT, "ignore2")
  adr = m.mj.jnt_qposadr[rootz]
  flags = jax.jit(lambda q: env.feet_contact(env.refreshed_data(q, jnp.zeros(m.mj.nv),
                                                                  collide=True)))
  for h, want in ((d - 5e-4, 1.0), (d + 5e-4, 0.0), (-1e-3, 1.0), (0.02, 0.0)):
    q = np.array(m.mj.qpos0, np.float32)
    q[adr] += h - low
    assert float(flags(jnp.asarray(q))[0]) == want, h

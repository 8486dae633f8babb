"""The bridge's conversions (parity/convert.py): every recorded Bullet state round-trips through
the MuJoCo model's (qpos, qvel) exactly."""
import numpy as np
import pytest

from envdesign_jax.parity import bridge
from envdesign_jax.parity.convert import from_mujoco, to_mujoco

pytest.importorskip("pybullet")
pytest.importorskip("gym")
pytestmark = pytest.mark.parity


@pytest.mark.parametrize("robot", list(bridge.ROBOTS))
def test_recorded_states_round_trip(robot, recorded):
  _, tr = recorded(robot)
  assert len(tr) >= 200
  for x in tr[::25]:
    qpos, qvel = to_mujoco(robot, x.after)
    back = from_mujoco(robot, qpos, qvel, like=x.after)
    np.testing.assert_allclose(back.q, x.after.q, atol=1e-9)
    np.testing.assert_allclose(back.qd, x.after.qd, atol=1e-9)
    np.testing.assert_allclose(back.base_pos, x.after.base_pos, atol=1e-9)
    np.testing.assert_allclose(back.base_lin, x.after.base_lin, atol=1e-9)
    np.testing.assert_allclose(back.base_ang, x.after.base_ang, atol=1e-9)

"""The MJX ports against the ORIGINAL PyBullet envs (issue 3). Run alone: ``pytest -m parity``.

Each robot's original env, port probe and 200 recorded random-action transitions are built once
per module; the port's functions are jitted once per robot (one compile each for the batched
judge, the lag-model judge, the batched reset and the padded batched step). The 100-episode
random-policy comparison runs only in ``python -m envdesign_jax.parity`` (PARITY.md); here 16
episodes of at most 100 steps are compared within wide bounds.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest

pytest.importorskip("pybullet")
pytest.importorskip("gym")
pytest.importorskip("scipy")

from envdesign_jax import parity as P  # noqa: E402
from envdesign_jax.bullet import original as O  # noqa: E402

pytestmark = pytest.mark.parity
ROBOTS = list(O.ROBOTS)


@functools.lru_cache(maxsize=None)
def _setup(robot):
  env = O.load_original(robot, seed=0)
  tr = O.record(robot, 200, seed=1, env=env)
  rows, data = P.check_transitions(robot, env=env, transitions=tr)
  return env, tr, rows, data


def _failures(rows, select=lambda r: True):
  return [r.fmt() for r in rows if select(r) and r.ok is False]


@pytest.mark.parametrize("robot", ROBOTS)
def test_model(robot):
  env = _setup(robot)[0]
  rows = P.check_model(robot, env)
  assert not _failures(rows), P.table([r for r in rows if r.ok is False])


@pytest.mark.parametrize("robot", ROBOTS)
def test_recorded_states_cover_episode_boundaries(robot):
  _, tr, _, _ = _setup(robot)
  assert len(tr) >= 200
  # the bridge round-trips every recorded state through the MuJoCo conventions exactly
  from envdesign_jax.bullet.convert import from_mujoco, to_mujoco
  for x in tr[::25]:
    qpos, qvel = to_mujoco(robot, x.after)
    back = from_mujoco(robot, qpos, qvel, like=x.after)
    np.testing.assert_allclose(back.q, x.after.q, atol=1e-9)
    np.testing.assert_allclose(back.qd, x.after.qd, atol=1e-9)
    np.testing.assert_allclose(back.base_pos, x.after.base_pos, atol=1e-9)
    np.testing.assert_allclose(back.base_lin, x.after.base_lin, atol=1e-9)
    np.testing.assert_allclose(back.base_ang, x.after.base_ang, atol=1e-9)


@pytest.mark.parametrize("robot", ROBOTS)
def test_observation(robot):
  """Issue check 2: the port's observation on >= 200 visited states, within 1e-4 per term, and
  the foot contact flags equal wherever the contact is unambiguous."""
  rows = _setup(robot)[2]
  bad = _failures(rows, lambda r: r.check == "2 obs")
  assert not bad, P.table([r for r in rows if r.check == "2 obs" and r.ok is False])


@pytest.mark.parametrize("robot", ROBOTS)
def test_reward_and_termination(robot):
  """Issue check 3: every reward term and the done flag on the recorded transitions (1e-4)."""
  rows = _setup(robot)[2]
  bad = _failures(rows, lambda r: r.check == "3 reward")
  assert not bad, P.table([r for r in rows if r.check == "3 reward" and r.ok is False])


@pytest.mark.parametrize("robot", ROBOTS)
def test_bullet_link_lag_model(robot):
  """The bridge's own claim: the originals read link poses one substep late. Fed that way, the
  port's observation and reward functions match every term and done (1e-4; PARITY.md note A)."""
  rows = _setup(robot)[2]
  lag = [r for r in rows if "Bullet link lag" in r.quantity]
  bad = [r for r in lag if r.error is None or r.error > 1e-4]
  assert not bad, P.table(bad)


@pytest.mark.parametrize("robot", ROBOTS)
def test_reset_distribution(robot):
  """Issue check 4: two-sample KS per actuated joint over 1000 resets; same base pose."""
  rows = P.check_reset(robot, n=1000, env=_setup(robot)[0])
  assert not _failures(rows), P.table([r for r in rows if r.ok is False])


@pytest.mark.parametrize("robot", ROBOTS)
def test_free_flight(robot):
  """Issue check 5: one control step held clear of the floor; velocity change within 0.2 %."""
  rows = P.check_free_flight(robot, n=8, env=_setup(robot)[0])
  assert not _failures(rows), P.table([r for r in rows if r.ok is False])


@pytest.mark.parametrize("robot", ROBOTS)
def test_contact_dynamics_wide_bounds(robot):
  """Issue check 6 (wide bounds): synced 1/10-step divergence, zero-action rest and fall, and a
  short random-policy comparison (16 episodes, <= 100 steps each)."""
  rows = P.check_contact(robot, n_sync=16, n_ep=16, rest_steps=150, env=_setup(robot)[0],
                         max_ep_steps=100)
  assert not _failures(rows), P.table([r for r in rows if r.ok is False])

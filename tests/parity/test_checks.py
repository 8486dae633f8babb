"""The MJX ports against the ORIGINAL PyBullet envs (parity/checks/). Alone: ``pytest -m parity``.

Each robot's original env and 200 recorded random-action transitions are built once per session
(conftest.py); the port's functions are jitted once per robot (one compile each for the batched
judge with the lag-model judge, the batched reset and the padded batched step). The random-policy
rows run on fewer or shorter episodes than ``python -m envdesign_jax.parity`` (PARITY.md, 100
full episodes per engine): see EPISODES.
"""
from __future__ import annotations

import pytest

from envdesign_jax.parity import bridge, checks
from envdesign_jax.parity import tolerances as T
from envdesign_jax.parity.checks import episodes
from envdesign_jax.parity.port import get_port
from envdesign_jax.parity.rows import table

pytest.importorskip("pybullet")
pytest.importorskip("gym")
pytestmark = pytest.mark.parity
ROBOTS = list(bridge.ROBOTS)


_TRANSITION_ROWS = {}


def _rows(recorded, robot):
  """Rows of checks 2 and 3 on the recorded transitions, computed once per robot."""
  if robot not in _TRANSITION_ROWS:
    env, tr = recorded(robot)
    _TRANSITION_ROWS[robot] = checks.check_transitions(robot, env=env, transitions=tr)[0]
  return _TRANSITION_ROWS[robot]


def _failed(rows, select=lambda r: True):
  return [r for r in rows if select(r) and r.ok is False]


@pytest.mark.parametrize("robot", ROBOTS)
def test_model(robot, recorded):
  bad = _failed(checks.check_model(robot, recorded(robot)[0]))
  assert not bad, table(bad)


@pytest.mark.parametrize("robot", ROBOTS)
def test_observation(robot, recorded):
  """Check 2: the port's observation on >= 200 visited states, within 1e-4 per term, and the
  foot contact flags equal wherever the contact is unambiguous."""
  bad = _failed(_rows(recorded, robot), lambda r: r.check == "2 obs")
  assert not bad, table(bad)


@pytest.mark.parametrize("robot", ROBOTS)
def test_reward_and_termination(robot, recorded):
  """Check 3: every reward term and the done flag on the recorded transitions (1e-4)."""
  bad = _failed(_rows(recorded, robot), lambda r: r.check == "3 reward")
  assert not bad, table(bad)


@pytest.mark.parametrize("robot", ROBOTS)
def test_bullet_link_lag_model(robot, recorded):
  """The bridge's own claim: the originals read link poses one substep late. Fed that way, the
  port's observation and reward functions match every term and done (1e-4; PARITY.md note A)."""
  lag = [r for r in _rows(recorded, robot) if "Bullet link lag" in r.quantity]
  bad = [r for r in lag if r.error is None or r.error > T.OBS_ABS]
  assert not bad, table(bad)


@pytest.mark.parametrize("robot", ROBOTS)
def test_reset_distribution(robot, recorded):
  """Check 4: two-sample KS per actuated joint over 1000 resets; same base pose."""
  bad = _failed(checks.check_reset(robot, n=1000, env=recorded(robot)[0]))
  assert not bad, table(bad)


@pytest.mark.parametrize("robot", ROBOTS)
def test_free_flight(robot, recorded):
  """Check 5: one control step held clear of the floor; velocity change within 0.2 %."""
  bad = _failed(checks.check_free_flight(robot, n=8, env=recorded(robot)[0]))
  assert not bad, table(bad)


@pytest.mark.parametrize("robot", ROBOTS)
def test_contact_dynamics_wide_bounds(robot, recorded):
  """Check 6 (wide bounds): synced 1/10-step divergence, zero-action rest and fall."""
  rows = checks.check_contact(robot, n_sync=16, n_ep=0, rest_steps=150, env=recorded(robot)[0])
  bad = _failed(rows)
  assert not bad, table(bad)


# (episodes, step cap): every Hopper, Walker2D and Humanoid episode ends well before the cap;
# the Ant's and HalfCheetah's are cut at 200 steps (HalfCheetah never ends)
EPISODES = {"hopper": (100, 200), "walker2d": (100, 200), "humanoid": (100, 200),
            "ant": (100, 1000), "halfcheetah": (100, 1000)}
# Ant and HalfCheetah live for the whole 1000-step limit under random actions: episodes cut at
# 200 steps weigh the drop onto the floor and measure another flag fraction (Ant's feet 0.77-0.88
# vs 0.95-0.97 over whole episodes), so they run whole, as PARITY.md's rows do, and take minutes:
# marked slow (CI skips them; `pytest -m parity` runs them).
RANDOM_POLICY_ROBOTS = ("hopper", "walker2d", "humanoid") + tuple(
    pytest.param(r, marks=pytest.mark.slow) for r in ("ant", "halfcheetah"))


@pytest.mark.parametrize("robot", RANDOM_POLICY_ROBOTS)
def test_random_policy_flags_alive_and_return(robot, recorded):
  """Check 6, random policy (issue 11): the fraction of steps each foot is flagged (0.05
  absolute), HalfCheetah's alive per step (0.1) and the mean return (10 %), both engines
  under uniform random actions, every row asserted (PARITY.md, note G)."""
  env = recorded(robot)[0]
  n, cap = EPISODES[robot]
  eb = episodes.bullet_episodes(env, n, 5, cap)
  em = episodes.port_episodes(get_port(robot), n, 5, cap)
  rows = episodes.episode_rows(robot, env.robot.foot_list, eb, em)
  flag_rows = [r for r in rows if "fraction of steps" in r.quantity]
  assert len(flag_rows) == len(env.robot.foot_list) and all(r.ok is not None for r in flag_rows)
  assert (robot != "halfcheetah") or any("alive" in r.quantity and r.ok is not None
                                         for r in rows)
  bad = _failed(rows)
  assert not bad, table(bad)

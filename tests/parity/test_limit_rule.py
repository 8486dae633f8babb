"""Bullet's joint-limit rule, measured in the originals (PARITY.md note H): a joint at most
0.04 rad beyond its limit is sent back at 0.2 x violation / h by one substep (h = 0.0165/4), a
deeper one gets no push at all. The port's limits (solreflimit 0 -200) push nothing back, which
is why the Humanoid, whose knees are 0.0349 rad beyond their range at q = 0, falls from q = 0
sooner in Bullet (note H)."""
import pytest

from envdesign_jax.parity import bridge

pytestmark = pytest.mark.parity


@pytest.mark.parametrize("robot, joint", [("humanoid", "right_knee"), ("ant", "ankle_1")])
def test_bullet_pushes_back_a_shallow_limit_violation_only(robot, joint):
  env = bridge.load_original(robot)
  for violation in (0.01, 0.03, 0.039, -0.01):        # above the upper / below the lower limit
    qd, rate = bridge.limit_push_speed(env, joint, violation)
    assert qd / rate == pytest.approx(0.2, abs=0.005), (violation, qd / rate)
  for violation in (0.041, 0.1, 0.5, -0.1):
    qd, _ = bridge.limit_push_speed(env, joint, violation)
    assert abs(qd) < 1e-6, (violation, qd)
  env.close()

"""How long one study call takes on a GPU as it lays its compiles out (GpuTimings.as_called),
and the device call sized from that (estimate.device_call): against timelines and costs worked
by hand."""
from __future__ import annotations

import pytest

from envdesign_jax.study.estimate import GpuTimings, Program, device_call

BUDGET = 100_000


def test_a_call_s_compiles_are_laid_out_as_the_study_trains():
  """GpuTimings.as_called against timelines worked by hand (seconds): Hopper 2000 us and Ant
  3000 us an env step (200 s and 300 s for 100k), a static compile 90 s, a held one 150 s."""
  t = GpuTimings(env_us={"hopper": [2000.0], "ant": [3000.0]},
                 robot_compile_s={("hopper", False): [90.0], ("ant", True): [150.0]})
  h, ant_held = Program("hopper", BUDGET), Program("ant", BUDGET, held=True)
  # h compiles 0-90, trains 90-290 while Ant's held compiles (90-240); Ant trains 290-590
  # while h compiles (290-380); the last h trains 590-790 while the early phase compiles
  # (590-680); phase trains 790-990 while pre-trained compiles (790-880); it trains 990-1190
  first = [h, ant_held, h]
  second = [Program("hopper", BUDGET, early=True), h]
  assert t.as_called(first, second) == pytest.approx(1190 / 60)
  # the second pass's first program, not early, compiles in front of its training:
  # h 90-290, pre-trained compiles 290-380 and trains 380-580
  assert t.as_called([h], [h]) == pytest.approx(580 / 60)
  # a compile longer than the training before it shows by the difference: 300 s compiles,
  # h 300-500 while the next compiles (300-600), which then trains 600-800
  slow = GpuTimings(env_us={"hopper": [2000.0]}, robot_compile_s={("hopper", False): [300.0]})
  assert slow.as_called([h, h], []) == pytest.approx(800 / 60)
  # only stage-2 programs (their baseline finished before the call): the first compiles itself
  assert t.as_called([], [h, h]) == pytest.approx((90 + 200 + 200) / 60)
  # a robot with no GPU timing: no layout
  assert t.as_called([h, Program("walker2d", BUDGET)], []) is None
  assert t.as_called([], []) is None


def test_a_device_call_is_sized_from_the_estimate():
  """MAX_MIN a minute over the estimate (rounded up); study.sh waits 500 s in its first call and
  540 s in each next; the wait adds the 40 s of writing the sections after MAX_MIN, the budget a
  start (180 s), 20 s a call (2026-12-24's costs) and the time spent after MAX_MIN."""
  one = device_call(4.8)                         # 360 + 40 s: one call
  assert (one.max_min, one.calls, one.budget_s) == (6, 1, 180 + 400 + 20)
  full = device_call(19.0)                       # 1240 s: 500 + 540 + 200, three calls
  assert (full.max_min, full.calls, full.budget_s) == (20, 3, 180 + 1240 + 60)
  assert device_call(7.0).max_min == 8           # a whole minute still gets its minute
  assert device_call(5.5).calls == 1             # 420 + 40 s: within the first call's 500 s
  assert device_call(6.1).calls == 2             # 480 + 40 s: the reports need a second call
  # two cross-tests after MAX_MIN (60 s each): 480 + 120 + 40 s waited in two calls
  two = device_call(7.0, after_s=120.0)
  assert (two.max_min, two.calls, two.budget_s) == (8, 2, 180 + 640 + 40)
  with pytest.raises(ValueError, match=r"after_s must be a finite number >= 0, got -1"):
    device_call(7.0, after_s=-1)
  for bad in (-1.0, float("nan"), float("inf")):
    with pytest.raises(ValueError, match=r"minutes must be a finite number >= 0, got"):
      device_call(bad)

"""--plan's step for the stage-2 kinds of program (study.estimate.KINDS): on a pre-trained
representation the frozen actor's layers run in every forward pass, so on 2026-12-24 (H100)
such programs stepped 11-19 % slower than their robot's others, and the plan that took its
robot's median for them said 15.6 min for a call that took 17.5. A program of a kind steps as
its robot's programs of that kind did, else as its robot's others times the ratio seen on the
robots that have both."""
from __future__ import annotations

import json
import os

import pytest

from envdesign_jax.study.estimate import GpuTimings, Program, gpu_timings, kind_of
from envdesign_jax.td3 import TD3Config

CONFIG = TD3Config(total_steps=100000)


def _timed(out, robot, name, us, compile_s=0.0, representation=None, env_kwargs=None):
  d = os.path.join(out, "runs", robot, name)
  os.makedirs(d)
  with open(os.path.join(d, "config.json"), "w") as f:
    json.dump({"robot": robot, "seeds": [7], "env_kwargs": env_kwargs or {}, "conditions": [{}],
               "td3": CONFIG.to_dict(), "representation": representation}, f)
  with open(os.path.join(d, "timing.json"), "w") as f:
    json.dump({"us_per_training_step": us, "compile_s": compile_s, "periods_this_call": 20,
               "device": "NVIDIA H100 80GB HBM3"}, f)


def test_a_pre_trained_program_steps_as_its_kind_did(tmp_path):
  # Hopper: others 2000 and 2200 (median 2100), pre-trained 2520 (1.2x); Ant: others 3000,
  # pre-trained 3300 (1.1x); Walker2D: others only, 2000
  _timed(tmp_path, "hopper", "a", 2000.0, 100.0)
  _timed(tmp_path, "hopper", "b", 2200.0)
  _timed(tmp_path, "hopper", "p", 2520.0, representation="/x/runs/hopper/a:0@20")
  _timed(tmp_path, "ant", "a", 3000.0)
  _timed(tmp_path, "ant", "p", 3300.0, representation="/x/runs/ant/a:0@20")
  _timed(tmp_path, "walker2d", "a", 2000.0)
  t = gpu_timings(str(tmp_path))
  assert t.env_us["hopper"] == [2000.0, 2200.0] and t.kind_us == {
      "pre-trained": {"hopper": [2520.0], "ant": [3300.0]}}
  assert t.step_us("hopper") == pytest.approx(2100.0)       # the pre-trained run left out
  assert t.step_us("hopper", kind="pre-trained") == pytest.approx(2520.0)
  # Walker2D has no pre-trained run: its 2000 x the median of 1.2 and 1.1
  assert t.step_us("walker2d", kind="pre-trained") == pytest.approx(2000.0 * 1.15)
  # one program of 100k env steps: the compile (Hopper's 100 s) + 100000 x 2520 us
  assert t.minutes("hopper", 100000, False, kind="pre-trained") == pytest.approx(352.0 / 60)
  assert t.minutes("hopper", 100000, False) == pytest.approx(310.0 / 60)
  # a call of Walker2D's baseline then its pre-trained (compiled in front: 100 s each)
  called = t.as_called([Program("walker2d", 100000)], [Program("walker2d", 100000,
                                                               kind="pre-trained")])
  assert called == pytest.approx((100 + 200 + 100 + 230) / 60)


def test_without_a_robot_that_has_both_the_step_is_the_robot_s_own():
  t = GpuTimings(env_us={"hopper": [2000.0]}, kind_us={"pre-trained": {"ant": [3300.0]}})
  assert t.step_us("hopper", kind="pre-trained") == pytest.approx(2000.0)   # no ratio known
  assert t.step_us("ant") == pytest.approx(3300.0)          # only pre-trained runs: theirs
  assert t.timed("ant") and not t.timed("walker2d")
  assert t.minutes("walker2d", 100000, False, kind="pre-trained") is None


def test_a_phase_program_is_a_kind_of_its_own(tmp_path):
  _timed(tmp_path, "hopper", "a", 2000.0, 100.0)
  _timed(tmp_path, "hopper", "f", 2300.0, env_kwargs={"phase": True})
  _timed(tmp_path, "halfcheetah", "a", 3000.0)
  t = gpu_timings(str(tmp_path))
  assert t.kind_us == {"phase": {"hopper": [2300.0]}} and t.step_us("hopper") == 2000.0
  assert t.step_us("halfcheetah", "phase") == pytest.approx(3000.0 * 1.15)
  assert t.step_us("halfcheetah", "pre-trained") == pytest.approx(3000.0)  # no ratio known
  assert kind_of((("phase", True),), None) == "phase"
  assert kind_of((), "/x/runs/hopper/a:0@20") == "pre-trained" and kind_of({}, None) is None

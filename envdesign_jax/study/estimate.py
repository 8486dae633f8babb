"""How long a study program will take on a GPU, from the GPU runs already under ``--out``.

``--plan`` uses it to size a device call (MAX_MIN of experiments/gpu/study.sh). The training
step is launch-bound on a GPU, so a program's cost is set by its robot's env step, not by how
many runs it holds (experiments/gpu/README.md); an estimate is therefore

    compile + env steps x (the robot's median microseconds per env step)

with the step the median over the timing.json of every run folder under ``<out>/runs`` that a
GPU trained: per env step = ``us_per_training_step`` / the env's action_repeat (1 for a held
program, which steps by env steps: td3.repeat), and the compile (init and step-0 evaluation
included) the largest one recorded for a program of the same kind (held or not), as the
compiles of older records left the init out. Every program is counted with its compile: the
first of a call and each pre-trained program compile before they train, the others (the phase
program too: study.train.stage2_ahead) compile while the one before them trains (run.ahead), so
the sum is an upper bound by up to one compile a program (and by the part already trained for a
run cut off that resumes: it is counted whole, as a study call on a GPU keeps no replay buffer
and starts such a run over). Runs of the same robot differ by about 20 % in their step (more
runs, another card), so this is a guide for planning, not a measurement.
"""
from __future__ import annotations

import dataclasses
import json
import os
import statistics


@dataclasses.dataclass
class GpuTimings:
  """Per robot the us per env step of each GPU program; per kind (held: True) the compiles."""

  env_us: dict[str, list[float]] = dataclasses.field(default_factory=dict)
  compile_s: dict[bool, list[float]] = dataclasses.field(default_factory=dict)
  devices: dict[str, set[str]] = dataclasses.field(default_factory=dict)    # per robot

  def minutes(self, robot: str, env_steps: int, held: bool) -> float | None:
    """The estimate of one program (module docstring), or None without a GPU timing of
    ``robot``."""
    if not self.env_us.get(robot):
      return None
    compiles = self.compile_s.get(held) or self.compile_s.get(not held) or [0.0]
    return (max(compiles) + env_steps * statistics.median(self.env_us[robot]) * 1e-6) / 60.0


def _read(path: str) -> dict | None:
  try:
    with open(path) as f:
      out = json.load(f)
  except (OSError, ValueError):
    return None
  return out if isinstance(out, dict) else None


def _entry(timing: dict, record: dict):
  """(us per env step, compile s or 0, held, device) of one GPU program's timing, or None for
  a CPU's, a call that trained nothing, or a record this cannot read."""
  device = timing.get("device")
  if not isinstance(device, str) or device.lower().startswith("cpu"):
    return None
  try:
    us, ran = float(timing["us_per_training_step"]), int(timing["periods_this_call"])
    held = bool((record.get("td3") or {}).get("max_repeat"))
    k = 1 if held else int(record.get("action_repeat") or 1)
    compile_s = float(timing.get("compile_s") or 0.0)
  except (KeyError, TypeError, ValueError, AttributeError):
    return None
  if not (ran > 0 and us > 0 and k > 0):
    return None
  return us / k, compile_s, held, device


def gpu_timings(out: str) -> GpuTimings:
  """The GPU timings of every run folder under ``<out>/runs`` (a CPU's are left out)."""
  t = GpuTimings()
  root = os.path.join(out, "runs")
  for robot in sorted(os.listdir(root)) if os.path.isdir(root) else []:
    if not os.path.isdir(os.path.join(root, robot)):
      continue
    for name in sorted(os.listdir(os.path.join(root, robot))):
      d = os.path.join(root, robot, name)
      timing, record = _read(os.path.join(d, "timing.json")), _read(os.path.join(d, "config.json"))
      got = _entry(timing, record) if timing and record else None
      if got is None:
        continue
      us, compile_s, held, device = got
      t.env_us.setdefault(robot, []).append(us)
      if compile_s > 0:
        t.compile_s.setdefault(held, []).append(compile_s)
      t.devices.setdefault(robot, set()).add(device)
  return t

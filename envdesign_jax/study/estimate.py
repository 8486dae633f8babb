"""How long a study program will take on a GPU, from the GPU runs already under ``--out``.

``--plan`` uses it to size a device call (MAX_MIN of experiments/gpu/study.sh). The training
step is launch-bound on a GPU, so a program's cost is set by its robot's env step, not by how
many runs it holds (experiments/gpu/README.md); an estimate is therefore

    compile + env steps x (the robot's median microseconds per env step)

with both medians taken over the timing.json of every run folder under ``<out>/runs`` that a
GPU trained: per env step = ``us_per_training_step`` / the env's action_repeat (1 for a held
program, which steps by env steps: td3.repeat), and the compile (init and step-0 evaluation
included) the largest one recorded for a program of the same kind (held or not), as the
compiles of older records left the init out. Every program is counted with its compile: the
first of a call and every stage-2 program compile before they train, the others compile while
the one before them trains (run.ahead), so the sum is an upper bound by up to one compile a
program. Runs of the same robot differ by about 20 % in their step (more runs, another card),
so this is a guide for planning, not a measurement.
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
  devices: set[str] = dataclasses.field(default_factory=set)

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
      return json.load(f)
  except (OSError, ValueError):
    return None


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
      if not timing or not record or str(timing.get("device", "cpu")).lower().startswith("cpu"):
        continue
      if not timing.get("periods_this_call") or not timing.get("us_per_training_step"):
        continue
      held = bool(record.get("td3", {}).get("max_repeat"))
      k = 1 if held else int(record.get("action_repeat", 1))
      t.env_us.setdefault(robot, []).append(float(timing["us_per_training_step"]) / k)
      if timing.get("compile_s"):
        t.compile_s.setdefault(held, []).append(float(timing["compile_s"]))
      t.devices.add(str(timing["device"]))
  return t

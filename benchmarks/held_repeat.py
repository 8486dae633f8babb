"""Action repeats 2, 3 and 4: three static programs (an env of action_repeat k each) against one
held program (TD3Config.max_repeat = 4, the repeat a traced per-run count; td3/repeat.py), side
by side in one process on one device. What a study pays for control_frequency on one robot.

Each program trains ``--seeds`` seeds per repeat; timed are whole learning periods of
``--steps`` env steps (the start phase is the period before; evaluation cut to one step), the
median of ``--repeats`` after a warm-up. The table gives seconds per 1000 env steps for each
static program, their sum, the held program and the ratio held / sum (below 1: the held program
is cheaper). On a CPU the update work sets the cost (the held program makes every run's update
at every env step, kept where its agent step completes: more arithmetic than the three static
programs together); on a GPU at a few runs per program the env step's launches set it.

    python -m benchmarks.held_repeat --steps 240 --hidden 64,64 --out /tmp/held.md   # a CPU
    python -m benchmarks.held_repeat --seeds 5 --steps 1200 --out $OUT/held.md         # a GPU
"""
from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time

from benchmarks.machine import emit, machine_name

REPEATS = (2, 3, 4)


def _program(robot, cfg, env_kwargs, conditions, n_seeds):
  import jax
  import jax.numpy as jnp

  from envdesign_jax import run as runner
  env, prog = runner.get_program(robot, env_kwargs, cfg, devices=jax.devices()[:1])
  tp, ep, ap = runner.condition_params(env, cfg, None, conditions)
  keys = jnp.stack([jax.random.PRNGKey(s) for s in range(n_seeds)])
  t = time.perf_counter()
  compile_s = prog.compile(prog.template(keys, tp), tp, ep, ap)
  box = {"state": prog.init(keys, tp)}

  def period(i):
    box["state"], m = prog.period(box["state"], i, tp, ep, ap)
    return m
  return period, compile_s, time.perf_counter() - t


def _median(fn, i, repeats):
  import jax
  times = []
  for _ in range(repeats):
    t = time.perf_counter()
    jax.block_until_ready(fn(i))
    times.append(time.perf_counter() - t)
  return statistics.median(times)


def bench(robot, n_seeds, steps, repeats, hidden, log=print):
  from envdesign_jax.td3 import TD3Config
  unit = 2 * 12                      # policy_freq 2 x lcm(2, 3, 4): every static program exists
  if steps % unit:
    raise ValueError(f"--steps must be a multiple of {unit}, got {steps}")
  cfg = TD3Config(total_steps=(2 + repeats + 1) * steps, start_steps=steps, eval_every=steps,
                  eval_episodes=1, eval_max_steps=1, hidden_sizes=hidden,
                  buffer_size=(2 + repeats + 1) * steps)
  rows = {}
  for k in REPEATS:
    period, c, _ = _program(robot, cfg, {"action_repeat": k}, None, n_seeds)
    period(0)
    period(1)                         # warm-up: the first learning period
    rows[f"static AR = {k}"] = (_median(period, 2, repeats), c)
    log(f"static AR={k}: {rows[f'static AR = {k}'][0]:.3f} s per period")
  held = dataclasses.replace(cfg, max_repeat=max(REPEATS))
  period, c, _ = _program(robot, held, None, [{"repeat": k} for k in REPEATS], n_seeds)
  period(0)
  period(1)
  rows["held, AR = 2, 3, 4"] = (_median(period, 2, repeats), c)
  return rows


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--robot", default="hopper")
  p.add_argument("--seeds", type=int, default=5, help="seeds per repeat (5, the study's GPU runs)")
  p.add_argument("--steps", type=int, default=1200, help="env steps per timed period (1200)")
  p.add_argument("--repeats", type=int, default=3, help="timed periods; the median is kept (3)")
  p.add_argument("--hidden", default="256,256", help="hidden sizes (the study's 256,256)")
  p.add_argument("--out", default=None, help="also write the markdown table to this file")
  a = p.parse_args(argv)
  hidden = tuple(int(x) for x in a.hidden.split(","))
  try:
    rows = bench(a.robot, a.seeds, a.steps, a.repeats, hidden)
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  per = lambda s: 1000.0 * s / a.steps
  static = sum(v[0] for k, v in rows.items() if k.startswith("static"))
  lines = [f"## held_repeat -- {machine_name()}", "",
           f"`python -m benchmarks.held_repeat --robot {a.robot} --seeds {a.seeds} --steps "
           f"{a.steps} --repeats {a.repeats} --hidden {a.hidden}`: {a.seeds} seeds per repeat, "
           "seconds per 1000 env steps of learning (median of the timed periods)", "",
           "| program | runs | s per 1000 env steps | compile s |", "|---|---:|---:|---:|"]
  for name, (s, c) in rows.items():
    n = a.seeds * (len(REPEATS) if name.startswith("held") else 1)
    lines.append(f"| {name} | {n} | {per(s):.3f} | {c:.1f} |")
  held = rows["held, AR = 2, 3, 4"][0]
  lines += [f"| the three static programs together | {3 * a.seeds} | {per(static):.3f} | |", "",
            f"held / static together: {held / static:.2f}"]
  emit(lines, a.out)
  return 0


if __name__ == "__main__":
  sys.exit(main())

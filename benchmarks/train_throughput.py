"""TD3 training throughput: wall time per training step for all seeds at once, per robot.

A training step is one env step plus one gradient iteration (critic every step, actor and
targets every second) for every seed together: one agent step of the vmapped training program,
exactly the code a run executes (``TD3.run_period``), timed over whole evaluation periods whose
evaluation is cut to one step. Also timed: a start-phase step (random actions, no update) and a
test-episode step (10 episodes per seed, batched). From these, the wall time of the study's
10-seed x 1M-step Hopper condition (25k start steps, 10 test episodes every 5000 steps, counted
as if every test episode lasted the full 1000 steps: an upper bound) is estimated.

    python -m benchmarks.train_throughput --out benchmarks/RESULTS_cpu.md            # CPU: small
    python -m benchmarks.train_throughput --robots hopper,walker2d,halfcheetah,ant,humanoid \\
        --seeds 1,10,100 --steps 1000 --out benchmarks/RESULTS.md                      # a GPU

Medians over ``--repeats`` timed periods after a warm-up; compile times are reported apart.
The replay capacity (``--buffer-size``) does not change the per-step cost (O(1) insertion,
a uniform gather), so it is kept small enough for 100 seeds.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

from benchmarks.machine import emit, machine_name


def _median_time(fn, repeats: int) -> float:
  import jax
  times = []
  for _ in range(repeats):
    t = time.perf_counter()
    jax.block_until_ready(fn())
    times.append(time.perf_counter() - t)
  return statistics.median(times)


def bench_robot(robot: str, n_seeds: int, steps: int, repeats: int, hidden, buffer_size: int,
                eval_episodes: int, log):
  """Returns a dict of timings (seconds) for ``n_seeds`` seeds of ``robot``."""
  import jax
  import jax.numpy as jnp

  from envdesign_jax import run as runner
  from envdesign_jax.td3 import TD3Config

  # Period 0 is all start phase, periods >= 1 all learning; evaluation cut to one step.
  cfg = TD3Config(total_steps=3 * steps, start_steps=steps, eval_every=steps, eval_episodes=1,
                  eval_max_steps=1, hidden_sizes=hidden, buffer_size=buffer_size)
  env, prog = runner.get_program(robot, None, cfg, devices=jax.devices()[:1])   # one device
  tp, ep, ap = runner.condition_params(env, cfg, None, None)
  keys = jnp.stack([jax.random.PRNGKey(s) for s in range(n_seeds)])
  template = prog.template(keys, tp)
  t = time.perf_counter()
  compile_s = prog.compile(template, tp, ep, ap)
  state = prog.init(keys, tp)
  jax.block_until_ready(state)
  init_s = time.perf_counter() - t
  box = {"state": state}

  def period(i):
    def run():
      box["state"], m = prog.period(box["state"], i, tp, ep, ap)
      return m
    return run

  period(0)()                                   # warm-up, fills the buffer a little
  random_s = _median_time(period(0), repeats) / steps
  period(1)()
  learn_s = _median_time(period(1), repeats) / steps

  # A test-episode step: step_state for n_seeds x eval_episodes envs at once.
  params = env.default_params
  n_env = n_seeds * eval_episodes

  def eval_steps(s):
    def body(s, _):
      a = jnp.zeros((n_env, env.action_size), jnp.float32)
      return jax.vmap(env.step_state, in_axes=(None, 0, 0))(params, s, a), None
    return jax.lax.scan(body, s, None, length=steps)[0]

  s0 = jax.vmap(env.reset_state, in_axes=(None, 0))(params, jax.random.split(
      jax.random.PRNGKey(0), n_env))
  f = jax.jit(eval_steps)
  t = time.perf_counter()
  f = f.lower(s0).compile()
  eval_compile_s = time.perf_counter() - t
  eval_step_s = _median_time(lambda: f(s0), repeats) / steps
  stats = jax.devices()[0].memory_stats() or {}
  out = dict(robot=robot, seeds=n_seeds, learn_step_s=learn_s, random_step_s=random_s,
             eval_step_s=eval_step_s, compile_s=compile_s + eval_compile_s, init_s=init_s,
             state_bytes=sum(x.nbytes for x in jax.tree.leaves(box["state"])),
             peak_bytes=stats.get("peak_bytes_in_use"))
  log(f"{robot:12s} {n_seeds:4d} seeds: training step {learn_s * 1e6:9.0f} us, start-phase "
      f"step {random_s * 1e6:9.0f} us, test step ({n_env} episodes) {eval_step_s * 1e6:9.0f} us "
      f"| compile {out['compile_s']:.0f} s | state {out['state_bytes'] / 2**30:.2f} GiB, peak "
      f"{(out['peak_bytes'] or 0) / 2**30:.2f} GiB")
  return out


def full_run_estimate(r, total=1_000_000, start=25_000, eval_every=5_000, ep_len=1000):
  """Seconds of the study's run from the measured per-step times (evaluations at step 0 and
  every eval_every steps, each at most ep_len steps)."""
  n_evals = total // eval_every + 1
  return ((total - start) * r["learn_step_s"] + start * r["random_step_s"]
          + n_evals * ep_len * r["eval_step_s"])


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--robots", default="hopper", help="comma-separated robots (hopper)")
  p.add_argument("--seeds", default=None,
                 help="comma-separated seed counts (default: 1,10,100 on a GPU, 1,10 on a CPU)")
  p.add_argument("--steps", type=int, default=None,
                 help="agent steps per timed period (default: 1000 on a GPU, 50 on a CPU)")
  p.add_argument("--repeats", type=int, default=3, help="timed periods; the median is kept (3)")
  p.add_argument("--hidden", default="256,256", help="network hidden sizes (the study's 256,256)")
  p.add_argument("--buffer-size", type=int, default=100_000, help="replay capacity (100000)")
  p.add_argument("--eval-episodes", type=int, default=10, help="test episodes per seed (10)")
  p.add_argument("--out", default=None, help="also write the markdown table to this file")
  p.add_argument("--json", default=None, help="also write the raw timings (seconds) as JSON")
  p.add_argument("--jax-cache", default=os.path.join(os.path.expanduser("~"), ".cache",
                                                     "envdesign_jax", "xla"),
                 help="persistent XLA compilation cache ('' to disable)")
  a = p.parse_args(argv)

  import jax
  if a.jax_cache:
    jax.config.update("jax_compilation_cache_dir", a.jax_cache)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 2.0)
  gpu = jax.default_backend() != "cpu"
  seeds = [int(x) for x in (a.seeds or ("1,10,100" if gpu else "1,10")).split(",")]
  steps = a.steps or (1000 if gpu else 50)
  if steps % 2:
    p.error("--steps must be even (policy_freq 2)")
  hidden = tuple(int(h) for h in a.hidden.split(","))
  log = lambda s: print(s, file=sys.stderr, flush=True)

  results = []
  machine = machine_name()

  def save_json():
    if a.json:
      import json
      with open(a.json, "w") as f:
        json.dump({"machine": machine, "xla_flags": os.environ.get("XLA_FLAGS", ""),
                   "results": results}, f, indent=1)

  for robot in a.robots.split(","):
    for n in seeds:
      results.append(bench_robot(robot.strip(), n, steps, a.repeats, hidden, a.buffer_size,
                                 a.eval_episodes, log))
      save_json()                                  # row by row: a cut-off run keeps its rows

  lines = [
      f"## TD3 training throughput on {machine}",
      "",
      f"jax {jax.__version__}; networks {a.hidden}, batch 100; a training step = one env step "
      "+ one gradient iteration (actor every 2nd) for all seeds at once; median of "
      f"{a.repeats} periods of {steps} steps. Test step: {a.eval_episodes} episodes per seed "
      "stepped together.",
      "",
      "| robot | seeds | training step (us) | per seed (us) | start-phase step (us) | "
      "test step (us) | compile (s) |",
      "|---|---:|---:|---:|---:|---:|---:|",
  ]
  for r in results:
    lines.append(f"| {r['robot']} | {r['seeds']} | {r['learn_step_s'] * 1e6:.0f} | "
                 f"{r['learn_step_s'] * 1e6 / r['seeds']:.0f} | {r['random_step_s'] * 1e6:.0f} "
                 f"| {r['eval_step_s'] * 1e6:.0f} | {r['compile_s']:.0f} |")
  ten = [r for r in results if r["robot"] == "hopper" and r["seeds"] == 10]
  if ten:
    r = ten[0]
    est = full_run_estimate(r)
    train_only = 975_000 * r["learn_step_s"] + 25_000 * r["random_step_s"]
    lines += [
        "",
        f"**Hopper, 10 seeds x 1M env steps** (25k start steps, 10 test episodes every 5000 "
        f"steps, every test episode counted at 1000 steps): estimated "
        f"**{est / 60:.1f} min** ({est:.0f} s: {train_only:.0f} s training, "
        f"{est - train_only:.0f} s evaluation at most), plus compile. "
        f"The goal of one 10-minute device command needs < 500 us per training step; "
        f"measured {r['learn_step_s'] * 1e6:.0f} us.",
    ]
  emit(lines, a.out)
  return 0


if __name__ == "__main__":
  sys.exit(main())

"""Control steps per second of the MJX ports (random actions, one jitted scan of env steps),
per robot and batch size, and on the CPU the PyBullet original's steps per second beside it.

    python -m benchmarks.env_throughput [--robots hopper,ant] [--batches 1,16,1024,8192]
        [--steps 100] [--repeats 3] [--bullet-steps 2000] [--out results.md]

Each figure is the median over --repeats timed calls of a compiled scan of --steps env steps
(4 physics substeps each) for the whole batch; compile time is excluded and reported apart.
"""
from __future__ import annotations

import argparse
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

import envdesign_jax as E
from benchmarks.machine import machine_name


def mjx_steps_per_second(robot: str, batch: int, steps: int, repeats: int):
  env = E.make(robot)
  params = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch,)), env.default_params)

  @jax.jit
  def run(state, key):
    def body(s, k):
      a = jax.random.uniform(k, (batch, env.action_size), minval=-1.0, maxval=1.0)
      s, _ = jax.vmap(env.autoreset_step)(params, s, a)
      return s, None
    s, _ = jax.lax.scan(body, state, jax.random.split(key, steps))
    return s

  state = jax.jit(jax.vmap(env.reset_state))(params, jax.random.split(jax.random.PRNGKey(0), batch))
  t0 = time.perf_counter()
  state = jax.block_until_ready(run(state, jax.random.PRNGKey(1)))
  compile_s = time.perf_counter() - t0
  times = []
  for i in range(repeats):
    t0 = time.perf_counter()
    state = jax.block_until_ready(run(state, jax.random.PRNGKey(2 + i)))
    times.append(time.perf_counter() - t0)
  med = statistics.median(times)
  return batch * steps / med, med / steps, compile_s


def bullet_steps_per_second(robot: str, steps: int) -> float:
  from envdesign_jax.parity.bridge import load_original
  env = load_original(robot)
  rng = np.random.default_rng(0)
  env.reset()
  t0 = time.perf_counter()
  for _ in range(steps):
    _, _, done, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
    if done:
      env.reset()
  return steps / (time.perf_counter() - t0)


def main():
  ap = argparse.ArgumentParser(description=__doc__,
                               formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--robots", default="hopper,walker2d,halfcheetah,ant,humanoid")
  ap.add_argument("--batches", default="1,16,1024,8192")
  ap.add_argument("--steps", type=int, default=100)
  ap.add_argument("--repeats", type=int, default=3)
  ap.add_argument("--bullet-steps", type=int, default=2000,
                  help="PyBullet original steps to time (CPU only; 0 to skip)")
  ap.add_argument("--out", default=None,
                  help="write the markdown table to this file (rewritten after each robot)")
  args = ap.parse_args()
  robots = args.robots.split(",")
  batches = [int(b) for b in args.batches.split(",")]
  on_cpu = jax.devices()[0].platform == "cpu"
  dev = machine_name()
  lines = [f"### env_throughput on {dev}", "",
           f"jax {jax.__version__}; {args.steps} env steps per timed scan; median of "
           f"{args.repeats}; "
           "steps/s = env (control) steps per second summed over the batch, 4 substeps each.", "",
           "| robot | " + " | ".join(f"batch {b}" for b in batches) +
           (" | PyBullet original (1 env) |" if on_cpu and args.bullet_steps else " |"),
           "|---|" + "---|" * len(batches) + ("---|" if on_cpu and args.bullet_steps else "")]
  for robot in robots:
    cells = []
    for b in batches:
      sps, per_step, comp = mjx_steps_per_second(robot, b, args.steps, args.repeats)
      print(f"{robot} batch {b}: {sps:,.0f} steps/s ({per_step * 1e3:.2f} ms per batched step, "
            f"compile {comp:.1f}s)", flush=True)
      cells.append(f"{sps:,.0f} ({per_step * 1e3:.2f} ms)")
    if on_cpu and args.bullet_steps:
      bsps = bullet_steps_per_second(robot, args.bullet_steps)
      print(f"{robot} PyBullet: {bsps:,.0f} steps/s", flush=True)
      cells.append(f"{bsps:,.0f}")
    lines.append(f"| {robot} | " + " | ".join(cells) + " |")
    if args.out:   # written row by row, so a run cut short still leaves what it measured
      with open(args.out, "w") as f:
        f.write("\n".join(lines) + "\n")
  table = "\n".join(lines) + "\n"
  print(table)


if __name__ == "__main__":
  main()

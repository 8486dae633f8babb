"""The cost of TD3's gradient iteration alone, for many runs at once: policy_freq (2) critic
updates and one actor + target update, vmapped over runs, on random batches (no env).

    python -m benchmarks.update_cost --runs 1,10,100 --out /tmp/update.md

Reports, per number of runs: the compiled program's matrix products (`dot` instructions in the
optimised HLO: on a GPU each is a cuBLAS launch), its fusions (roughly the other kernels) and
the median wall time of one iteration on this machine. Device-independent counts first: they
say what the program asks of a GPU even where none is at hand.
"""
from __future__ import annotations

import argparse
import re
import statistics
import sys
import time

import jax
import jax.numpy as jnp

from benchmarks.machine import emit, machine_name
from envdesign_jax.td3 import TD3Config, agent_params
from envdesign_jax.td3.buffer import Batch
from envdesign_jax.td3.losses import actor_update, critic_update, init_agent
from envdesign_jax.td3.networks import Networks


def build(n_runs: int, obs: int, act: int, hidden, batch: int, extra_dims: int = 0):
  """(jitted iteration, its args): agents [R], batches [R, 2, B]; ``extra_dims`` of the obs
  entries are fed to every layer (the phase inputs: td3.networks)."""
  nets = Networks(obs, act, hidden, extra_dims)
  ap = agent_params(TD3Config())
  agents = jax.vmap(lambda k: init_agent(nets, k))(jax.random.split(jax.random.PRNGKey(0), n_runs))
  k = jax.random.split(jax.random.PRNGKey(1), 4)
  shape = (n_runs, 2, batch)
  batches = Batch(obs=jax.random.normal(k[0], shape + (obs,)),
                  action=jax.random.uniform(k[1], shape + (act,), minval=-1, maxval=1),
                  reward=jax.random.normal(k[2], shape),
                  next_obs=jax.random.normal(k[3], shape + (obs,)),
                  terminated=jnp.zeros(shape), truncated=jnp.zeros(shape))
  keys = jax.random.split(jax.random.PRNGKey(2), (n_runs, 2))

  def iteration(agent, b, keys):
    for i in range(2):
      agent, _ = critic_update(nets, ap, agent, jax.tree.map(lambda x: x[i], b), keys[i])
    agent, _ = actor_update(nets, ap, agent, jax.tree.map(lambda x: x[1], b))
    return agent

  return jax.jit(jax.vmap(iteration), donate_argnums=0), (agents, batches, keys)


def measure(n_runs, obs, act, hidden, batch, repeats, extra_dims=0):
  f, (agents, batches, keys) = build(n_runs, obs, act, hidden, batch, extra_dims)
  compiled = f.lower(agents, batches, keys).compile()
  hlo = compiled.as_text()
  dots = len(re.findall(r"= \S+ dot\(", hlo))
  fusions = len(re.findall(r"= \S+ fusion\(", hlo))
  agents = compiled(agents, batches, keys)
  jax.block_until_ready(agents)
  times = []
  for _ in range(repeats):
    t = time.perf_counter()
    agents = compiled(agents, batches, keys)
    jax.block_until_ready(agents)
    times.append(time.perf_counter() - t)
  return dict(runs=n_runs, extra=extra_dims, dots=dots, fusions=fusions,
              wall_s=statistics.median(times))


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--runs", default="1,10,100")
  p.add_argument("--obs", type=int, default=15, help="observation size (Hopper's 15)")
  p.add_argument("--act", type=int, default=3, help="action size (Hopper's 3)")
  p.add_argument("--hidden", default="256,256")
  p.add_argument("--batch", type=int, default=100)
  p.add_argument("--extra-dims", default="0",
                 help="comma list: obs entries fed to every layer (2: the phase inputs), each "
                      "measured beside the others, added to --obs")
  p.add_argument("--repeats", type=int, default=20)
  p.add_argument("--label", default="", help="what this tree is (e.g. the commit)")
  p.add_argument("--out", default=None)
  a = p.parse_args(argv)
  hidden = tuple(int(h) for h in a.hidden.split(","))
  rows = [measure(int(n), a.obs + int(e), a.act, hidden, a.batch, a.repeats, int(e))
          for n in a.runs.split(",") for e in a.extra_dims.split(",")]
  lines = [f"## TD3 gradient iteration alone on {machine_name()} {a.label}", "",
           f"jax {jax.__version__}; obs {a.obs} (+ the extra dims of each row), act {a.act}, "
           f"networks {a.hidden}, batch {a.batch}; 2 critic updates + 1 actor/target update "
           f"per iteration; median of {a.repeats}.", "",
           "| runs | extra dims | dot instructions | fusions | wall per iteration (us) "
           "| per run (us) |",
           "|---:|---:|---:|---:|---:|---:|"]
  for r in rows:
    lines.append(f"| {r['runs']} | {r['extra']} | {r['dots']} | {r['fusions']} | "
                 f"{r['wall_s'] * 1e6:.0f} | "
                 f"{r['wall_s'] * 1e6 / r['runs']:.1f} |")
  emit(lines, a.out)
  return 0


if __name__ == "__main__":
  sys.exit(main())

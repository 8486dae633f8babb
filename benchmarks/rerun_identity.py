"""Is a rerun of the same program the same run? One compiled TD3 program (``--robot``, ``--seeds``
seeds, the study's network), trained twice from the same keys in one process, period by period;
then the state after the first half is copied to the host and back (what a checkpoint and a
resume do) and the second half trained from the copy. Every period's metrics and the final
agent state are compared bit for bit.

On a CPU XLA's programs are deterministic, so the three agree exactly. On a GPU some kernels
may not be (scatter-adds done with atomics sum in whatever order the threads arrive): then the
reruns part at some period and TD3 amplifies it, which says whether "rerunning does only what is
missing" and a resumed run can match an uninterrupted one there (results/README.md).

    python -m benchmarks.rerun_identity --steps 2000 --periods 4 --hidden 32,32   # a CPU, small
    python -m benchmarks.rerun_identity --out $OUT/rerun.md                       # a GPU
"""
from __future__ import annotations

import argparse
import sys
import time

from benchmarks.machine import emit, machine_name


def _leaves(tree):
  import jax
  import numpy as np
  return [np.asarray(x) for x in jax.tree_util.tree_leaves(jax.device_get(tree))]


def _differs(a, b) -> tuple[int, float]:
  """(number of leaves not equal bit for bit, the largest |a - b| over them)."""
  import numpy as np
  n, worst = 0, 0.0
  for x, y in zip(_leaves(a), _leaves(b), strict=True):
    if x.tobytes() != y.tobytes():
      n += 1
      if np.issubdtype(x.dtype, np.floating):
        worst = max(worst, float(np.nanmax(np.abs(x.astype(np.float64) - y.astype(np.float64)))))
  return n, worst


def run(robot, n_seeds, steps, periods, hidden, log=print):
  """{'compile_s', 'rows': [(period, rerun leaves differing, max diff, resumed differing, max)],
  'final': (rerun, resumed) differing leaves of the final agent state}."""
  import jax
  import jax.numpy as jnp

  from envdesign_jax import run as runner
  from envdesign_jax.td3 import TD3Config
  if periods < 2:
    raise ValueError(f"--periods must be at least 2 (the resume splits them), got {periods}")
  cfg = TD3Config(total_steps=(periods + 1) * steps, start_steps=steps, eval_every=steps,
                  eval_episodes=2, hidden_sizes=hidden, buffer_size=(periods + 1) * steps)
  env, prog = runner.get_program(robot, None, cfg, devices=jax.devices()[:1])
  tp, ep, ap = runner.condition_params(env, cfg, None, None)
  keys = jnp.stack([jax.random.PRNGKey(s) for s in range(n_seeds)])
  compile_s = prog.compile(prog.template(keys, tp), tp, ep, ap, keys)
  log(f"compiled in {compile_s:.1f} s")

  def train(state, first, last):
    ms = []
    for i in range(first, last):
      state, m = prog.period(state, i, tp, ep, ap)
      ms.append(jax.device_get(m))
    return state, ms

  t = time.perf_counter()
  s_a, m_a = train(prog.init(keys, tp), 0, periods + 1)
  log(f"first run: {time.perf_counter() - t:.1f} s")
  s_b, m_b = train(prog.init(keys, tp), 0, periods + 1)
  rerun = _differs(s_a.agent, s_b.agent)
  log(f"rerun: final agent state, leaves differing and max diff {rerun}")
  half = (periods + 1) // 2
  s_c, m_c = train(prog.init(keys, tp), 0, half)
  host = jax.device_get(s_c)                       # a checkpoint's round trip
  s_c = jax.tree_util.tree_map(lambda x, ref: jax.device_put(x, ref.sharding), host, s_c)
  s_c, m_c2 = train(s_c, half, periods + 1)
  m_c += m_c2
  resumed = _differs(s_a.agent, s_c.agent)
  log(f"resumed: final agent state, leaves differing and max diff {resumed}")
  rows = [(i, *_differs(m_a[i], m_b[i]), *_differs(m_a[i], m_c[i])) for i in range(periods + 1)]
  return {"compile_s": compile_s, "rows": rows, "final": (rerun, resumed), "half": half}


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--robot", default="hopper")
  p.add_argument("--seeds", type=int, default=5, help="seeds in the program (5)")
  p.add_argument("--steps", type=int, default=2000, help="env steps per period (2000)")
  p.add_argument("--periods", type=int, default=4, help="learning periods after the start (4)")
  p.add_argument("--hidden", default="256,256", help="hidden sizes (the study's 256,256)")
  p.add_argument("--out", default=None, help="also write the markdown table to this file")
  a = p.parse_args(argv)
  hidden = tuple(int(x) for x in a.hidden.split(","))
  try:
    r = run(a.robot, a.seeds, a.steps, a.periods, hidden)
  except ValueError as e:
    print(f"error: {e}", file=sys.stderr)
    return 2
  lines = [f"## rerun_identity -- {machine_name()}", "",
           f"`python -m benchmarks.rerun_identity --robot {a.robot} --seeds {a.seeds} --steps "
           f"{a.steps} --periods {a.periods} --hidden {a.hidden}`: compile {r['compile_s']:.1f} s;"
           f" the resumed run went through the host after period {r['half'] - 1}", "",
           "| period | rerun: metrics differing | max abs diff | resumed: metrics differing "
           "| max abs diff |", "|---:|---:|---:|---:|---:|"]
  for i, nb, db, nc, dc in r["rows"]:
    lines.append(f"| {i} | {nb} | {db:.3g} | {nc} | {dc:.3g} |")
  (nb, db), (nc, dc) = r["final"]
  lines += ["", f"final agent state: rerun {nb} leaves differ (max {db:.3g}), resumed {nc} "
            f"(max {dc:.3g}); 0 and 0 = the same run bit for bit"]
  emit(lines, a.out)
  return 0


if __name__ == "__main__":
  sys.exit(main())

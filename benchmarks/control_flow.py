"""Where a training step's time goes on a GPU, counted without one: the control flow and the
operations one TD3 training step executes, read off its jaxpr.

On XLA:GPU every executed loop iteration and every conditional reads its predicate back to the
host before the next launch (unless XLA records the loop/conditional into a CUDA-graph command
buffer), and every primitive left after fusion is at least one kernel launch. So the counts
below (per executed agent step, loops unrolled by their trip counts) bound the launch-bound cost
of a step from below: syncs x (device-to-host round trip) + kernels x (launch gap).

    python -m benchmarks.control_flow --robots hopper,humanoid [--out FILE]

The training step is the body of the training loop: the loop's own trip (one per two agent
steps) is not in its counts. ``jaxpr equations`` counts primitives before XLA's fusion (an
upper bound on kernels, not the kernel count); ``while``/``cond`` are the executions per agent
step. A ``while_loop`` whose trip count is data-dependent is counted once per execution with the
body counted once (``dynamic``).
"""
from __future__ import annotations

import argparse
import collections
import sys

from benchmarks.machine import emit


def count(jaxpr, mult=1, out=None):
  """Counter of executed primitives in ``jaxpr`` (a core.Jaxpr), loops times trip count."""
  out = collections.Counter() if out is None else out
  for eqn in jaxpr.eqns:
    name = eqn.primitive.name
    p = eqn.params
    if name == "scan":
      n = int(p["length"])
      unroll = max(1, int(p.get("unroll", 1)) if not isinstance(p.get("unroll"), bool) else
                   (n if p.get("unroll") else 1))
      out["loop iterations (scan)"] += mult * -(-n // unroll)   # XLA loop trips
      count(p["jaxpr"].jaxpr, mult * n, out)
    elif name == "while":
      out["loop iterations (while_loop, dynamic: counted once)"] += mult
      count(p["cond_jaxpr"].jaxpr, mult, out)
      count(p["body_jaxpr"].jaxpr, mult, out)
    elif name == "cond":
      out["conditionals (cond)"] += mult
      # the most expensive branch is the one that runs in a learning step
      sub = [count(b.jaxpr, mult) for b in p["branches"]]
      out.update(max(sub, key=lambda c: c["jaxpr equations"]))
    elif name in ("pjit", "jit", "closed_call", "core_call", "custom_jvp_call", "custom_vjp_call",
                  "remat", "checkpoint", "custom_vjp_call_jaxpr"):
      inner = p.get("jaxpr") or p.get("call_jaxpr") or p.get("fun_jaxpr")
      inner = getattr(inner, "jaxpr", inner)
      count(inner, mult, out)
    else:
      out["jaxpr equations"] += mult
  return out


def step_counts(robot: str, seeds: int):
  import jax
  import jax.numpy as jnp
  from mujoco import mjx

  import envdesign_jax as E
  from envdesign_jax import run as runner
  from envdesign_jax.td3 import TD3Config

  env = E.make(robot)
  params = env.default_params
  cfg = TD3Config(total_steps=4, start_steps=0, eval_every=2, eval_episodes=1, eval_max_steps=1,
                  buffer_size=1000)
  _, prog = runner.get_program(robot, None, cfg)
  td3 = prog.td3
  tp, _, ap = runner.condition_params(env, cfg, None, None)
  keys = jnp.stack([jax.random.PRNGKey(s) for s in range(seeds)])
  state = prog.template(keys, tp)
  ap0 = jax.tree.map(lambda x: x[0], ap)
  tp0 = jax.tree.map(lambda x: x[0], tp)
  s0 = jax.tree.map(lambda x: jax.ShapeDtypeStruct(x.shape[1:], x.dtype), state)   # [S, ...]

  def group(s):     # policy_freq (2) agent steps of learning: the training loop's body
    return jax.vmap(lambda s: td3._group(s, jnp.int32(10**6), tp0, ap0))(s)

  def env_step(s):
    return jax.vmap(lambda s: env.step_state(params, s, jnp.zeros(env.action_size)))(s)

  def physics_step(d):
    return jax.vmap(lambda d: mjx.step(env.model.mx, d))(d)

  out = {}
  out["training step (1 of 2 agent steps, actor every 2nd)"] = {
      k: v / cfg.policy_freq for k, v in count(jax.make_jaxpr(group)(s0).jaxpr).items()}
  out["env step (4 substeps + readout)"] = dict(count(
      jax.make_jaxpr(env_step)(s0.env_state).jaxpr))
  out["one mjx.step (physics substep)"] = dict(count(
      jax.make_jaxpr(physics_step)(s0.env_state.data).jaxpr))
  return out


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("--robots", default="hopper")
  p.add_argument("--seeds", type=int, default=10)
  p.add_argument("--out", default=None)
  a = p.parse_args(argv)
  lines = ["| robot | part | jaxpr equations | loop iterations (scan) | while_loop runs | "
           "conditionals |", "|---|---|---:|---:|---:|---:|"]
  for robot in a.robots.split(","):
    for part, c in step_counts(robot, a.seeds).items():
      lines.append(
          f"| {robot} | {part} | {c.get('jaxpr equations', 0):.0f} | "
          f"{c.get('loop iterations (scan)', 0):.1f} | "
          f"{c.get('loop iterations (while_loop, dynamic: counted once)', 0):.0f} | "
          f"{c.get('conditionals (cond)', 0):.1f} |")
  emit(lines, a.out)
  return 0


if __name__ == "__main__":
  sys.exit(main())

"""The MJX ports held against the ORIGINAL PyBullet envs, number by number.

    python -m envdesign_jax.parity --robot hopper            # one robot, table on stdout
    python -m envdesign_jax.parity --all --out PARITY.md     # all five, and the report file

Six checks per robot (PARITY.md): 1 model, 2 observation, 3 reward and termination, 4 initial
states, 5 free-flight dynamics, 6 contact dynamics (parity/checks/). Each ``check_*`` returns a
list of rows ``(check, quantity, bullet, port, error, bound, ok)``; ``ok`` is None where the row
is reported but not asserted. The PyBullet side always runs the original classes from the wheel
(parity/bridge.py); the port side is ``envdesign_jax.make(robot)`` (parity/port.py).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

from envdesign_jax.parity import bridge as O
from envdesign_jax.parity import text
from envdesign_jax.parity.checks import (
  check_contact,
  check_free_flight,
  check_model,
  check_reset,
  check_transitions,
)
from envdesign_jax.parity.rows import Row, table


def run_robot(robot, fast=False, log=print):
  """Every check of ``robot``, as the report runs them (``fast``: 10 random episodes, not 100)."""
  env = O.load_original(robot)
  t0 = time.time()
  rows = []
  rows += check_model(robot, env)
  rows += check_transitions(robot, n=200, env=env)[0]
  rows += check_reset(robot, n=1000, env=env)
  rows += check_free_flight(robot, env=env)
  rows += check_contact(robot, env=env, n_ep=10 if fast else 100)
  log(f"# {robot}: {time.time() - t0:.0f} s")
  env.close()
  return rows


def report(results) -> str:
  """PARITY.md: the fixed prose (parity/text.py) around one table per robot."""
  out = [text.INTRO]
  for robot, rows in results.items():
    out.append(f"\n## {robot}\n\n" + table(rows) + "\n")
  out.append(text.NOTES)
  return "\n".join(out)


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
  ap.add_argument("--robot", action="append", choices=O.ROBOTS)
  ap.add_argument("--all", action="store_true")
  ap.add_argument("--out", default=None, help="write the markdown report here (e.g. PARITY.md)")
  ap.add_argument("--fast", action="store_true", help="10 random episodes instead of 100")
  ap.add_argument("--rows", default=None, help="also save the rows as JSON here")
  ap.add_argument("--render", default=None, help="only re-render --out from saved JSON rows")
  args = ap.parse_args(argv)
  robots = list(O.ROBOTS) if args.all or not args.robot else args.robot
  results = {}
  if args.render:
    with open(args.render) as f:
      results = {k: [Row(**r) for r in v] for k, v in json.load(f).items()}
    robots = []
  for robot in robots:
    rows = run_robot(robot, fast=args.fast)
    results[robot] = rows
    print(f"\n## {robot}\n")
    print(table(rows))
    sys.stdout.flush()
    if args.rows:
      with open(args.rows, "w") as f:
        json.dump({k: [dataclasses.asdict(r) for r in v] for k, v in results.items()}, f)
  if args.out:
    with open(args.out, "w") as f:
      f.write(report(results))
    print(f"\nwrote {args.out}")
  n_fail = sum(r.ok is False for rows in results.values() for r in rows)
  return 1 if n_fail else 0

"""The MJX ports held against the ORIGINAL PyBullet envs, number by number.

    python -m envdesign_jax.parity --robot hopper            # one robot, table on stdout
    python -m envdesign_jax.parity --all --out PARITY.md     # all five, and the report file
    python -m envdesign_jax.parity --robot halfcheetah --out PARITY.md --merge
        # that robot's table regenerated, the others' kept from the file as they are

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
  """PARITY.md: the fixed prose (parity/text.py) around one table per robot (``results``:
  robot -> rows, or the table's markdown text as an earlier report has it)."""
  out = [text.INTRO]
  for robot, rows in results.items():
    out.append(f"\n## {robot}\n\n" + (rows if isinstance(rows, str) else table(rows)) + "\n")
  out.append(text.NOTES)
  return "\n".join(out)


def tables_of(report_text: str) -> dict[str, str]:
  """robot -> its table's markdown text, from a report written by ``report`` (robots in the
  report's order); a clear error if the text has no robot table."""
  found = {}
  for robot in O.ROBOTS:
    head = f"\n## {robot}\n\n"
    i = report_text.find(head)
    if i >= 0:
      body = report_text[i + len(head):]
      found[i] = (robot, body[:body.index("\n\n")] if "\n\n" in body else body)
  if not found:
    raise ValueError(f"no robot table (## {'/'.join(O.ROBOTS)}) in the report to merge into")
  return dict(found[i] for i in sorted(found))


def main(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
  ap.add_argument("--robot", action="append", choices=O.ROBOTS)
  ap.add_argument("--all", action="store_true")
  ap.add_argument("--out", default=None, help="write the markdown report here (e.g. PARITY.md)")
  ap.add_argument("--fast", action="store_true", help="10 random episodes instead of 100")
  ap.add_argument("--rows", default=None, help="also save the rows as JSON here")
  ap.add_argument("--render", default=None,
                  help="only re-render --out from saved JSON rows (--rows of an earlier run)")
  ap.add_argument("--merge", action="store_true",
                  help="keep the other robots' tables of the existing --out file")
  args = ap.parse_args(argv)
  robots = list(O.ROBOTS) if args.all or not args.robot else args.robot
  results = {}
  if args.merge:
    if not args.out:
      ap.error("--merge needs --out (the report to merge into)")
    with open(args.out) as f:
      results = tables_of(f.read())
  if args.render:
    with open(args.render) as f:
      results.update({k: [Row(**r) for r in v] for k, v in json.load(f).items()})
    robots = []
  for robot in robots:
    rows = run_robot(robot, fast=args.fast)
    results[robot] = rows
    print(f"\n## {robot}\n")
    print(table(rows))
    sys.stdout.flush()
    if args.rows:
      with open(args.rows, "w") as f:
        json.dump({k: [dataclasses.asdict(r) for r in v] for k, v in results.items()
                   if not isinstance(v, str)}, f)
  if args.out:
    results = {r: results[r] for r in O.ROBOTS if r in results}
    with open(args.out, "w") as f:
      f.write(report(results))
    print(f"\nwrote {args.out}")
  n_fail = sum(r.ok is False for rows in results.values() if not isinstance(rows, str)
               for r in rows)
  return 1 if n_fail else 0

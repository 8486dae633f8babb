"""python -m envdesign_jax.study SECTION[,SECTION...]|all [--robots R,R] [--budget STEPS]
[--seeds N] [--out DIR] [--preset full|small] [--max-minutes M] [--conditions NAME,NAME];
--list shows the sections and their conditions. In place of SECTION, PLAN items
"ROBOT=SECTION[,SECTION...] ROBOT=..." name each robot's own sections (one call for all of them,
as experiments/gpu/study.sh makes it: a program then compiles while the one before it trains,
from one robot to the next too).

Defaults: the paper's budget (1M env steps, 10 seeds 0..9, the study's TD3 settings: preset
full). Several sections named together train together: a run they share (every baseline) is
trained once, and conditions sharing a static config are one program. Writes <out>/<section>/
(curves.csv, figure.png, table.md/csv, findings.json, README.md), <out>/runs/<robot>/ (the run
folders) and <out>/STUDY.md; with --robots, a section's outputs cover those robots and every
other robot that has a run of the section in <out>. Rerunning trains only what is missing;
--conditions trains only the named conditions (the outputs still cover every condition and say
which are missing), so a section can be trained in parts that each fit the time at hand;
--plan prints the programs a call would train (and what is finished) and trains nothing.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import shlex
import sys
import time

from envdesign_jax.robots import ROBOTS
from envdesign_jax.study.plan import describe
from envdesign_jax.study.runner import check_conditions, run_sections
from envdesign_jax.study.sections import SECTIONS, get_sections, parse_items
from envdesign_jax.study.train import ProgramsFailed, Settings
from envdesign_jax.td3 import PRESETS


def list_sections(budget: int) -> str:
  lines = []
  for sec in SECTIONS.values():
    lines.append(f"{sec.name}: {sec.title} -- {sec.about}")
    for robot in sec.robots:
      names = [c.name for c in sec.conditions(robot, budget)]
      lines.append(f"    {robot}: {', '.join(names)} (reference {sec.reference})")
  return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
  p = argparse.ArgumentParser(prog="python -m envdesign_jax.study", description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("section", nargs="?", help=f"{', '.join(SECTIONS)}, comma separated, or all; "
                 "or PLAN items 'ROBOT=SECTION[,SECTION...] ROBOT=...' (no --robots then)")
  p.add_argument("--list", action="store_true", help="list the sections and their conditions")
  p.add_argument("--robots", default=None, help="comma separated (default: each section's own)")
  p.add_argument("--preset", default="full", choices=sorted(PRESETS),
                 help="TD3 run size (td3.PRESETS; default full: the study's settings)")
  p.add_argument("--budget", type=int, default=None, help="env steps per run (preset's: 1M)")
  p.add_argument("--seeds", type=int, default=None, help="seeds 0..N-1 (preset's: 10)")
  p.add_argument("--out", default="results", help="output folder (default results)")
  p.add_argument("--max-minutes", type=float, default=None,
                 help="stop training after this many minutes (finished runs kept; rerun resumes)")
  p.add_argument("--segment-evals", type=int, default=None,
                 help="evaluations between curve writes / checkpoints (preset's)")
  p.add_argument("--eval-every", type=int, default=None, help="env steps between evaluations")
  p.add_argument("--eval-episodes", type=int, default=None, help="test episodes per evaluation")
  p.add_argument("--start-steps", type=int, default=None, help="random-action env steps")
  p.add_argument("--hidden", default=None, help="hidden layer sizes, comma separated")
  p.add_argument("--no-buffer-checkpoints", action="store_true",
                 help="checkpoints hold the networks only (small); a cut-off run restarts")
  p.add_argument("--phase-period-fallback", type=float, default=None,
                 help="phase period T (s) where the baseline's gait gives none (tiny runs)")
  p.add_argument("--conditions", default=None,
                 help="train only these conditions (names as --list gives them, comma separated; "
                      "_ for a space: no_contacts; ROBOT:NAME for one robot's: hopper:pre-trained)")
  p.add_argument("--report-only", action="store_true", help="rewrite the outputs, train nothing")
  p.add_argument("--compile-ahead", default="auto", choices=("auto", "on", "off"),
                 help="compile the next program while one trains (auto: on a GPU/TPU, not on "
                      "a CPU)")
  p.add_argument("--plan", action="store_true",
                 help="print the programs this call would train (what is missing under --out) "
                      "and what is finished; train and write nothing")
  p.add_argument("--timings-from", default=None, metavar="DIR",
                 help="--plan's GPU estimates from the run folders under DIR/runs (default "
                      "--out), e.g. the folder a device's work folder was seeded from")
  return p


def _args_text(v) -> str:
  return ",".join(map(str, v)) if isinstance(v, tuple) else str(v)


def settings_from_args(args, log=print) -> Settings:
  preset = PRESETS[args.preset]
  over = {"total_steps": args.budget, "eval_every": args.eval_every,
          "eval_episodes": args.eval_episodes, "start_steps": args.start_steps,
          "hidden_sizes": tuple(int(x) for x in args.hidden.split(",")) if args.hidden else None}
  given = {k: v for k, v in over.items() if v is not None}
  try:
    config = dataclasses.replace(preset.config, **given)
  except ValueError as e:          # e.g. --budget below the preset's start_steps
    flags = {"total_steps": "--budget", "hidden_sizes": "--hidden"}
    said = ", ".join(f"{flags.get(k, '--' + k.replace('_', '-'))} {_args_text(v)}"
                     for k, v in given.items()) or "no option"
    raise ValueError(f"{e}: the TD3 settings are --preset {args.preset}'s, with {said} given; "
                     "set the others with --budget, --start-steps, --eval-every, "
                     "--eval-episodes, --hidden") from None
  n = args.seeds if args.seeds is not None else preset.seeds
  if n < 1:
    raise ValueError(f"--seeds must be >= 1, got {n}")
  deadline = None if args.max_minutes is None else time.time() + 60.0 * args.max_minutes
  return Settings(config, tuple(range(n)), args.out,
                  segment_evals=args.segment_evals or preset.segment_evals,
                  checkpoint_buffer=not args.no_buffer_checkpoints, deadline=deadline, log=log,
                  phase_period_fallback=args.phase_period_fallback,
                  compile_ahead={"auto": None, "on": True, "off": False}[args.compile_ahead])


def main(argv=None) -> int:
  p = build_parser()
  args = p.parse_args(argv)
  if args.list:
    print(list_sections(args.budget or PRESETS[args.preset].config.total_steps))
    return 0
  if not args.section:
    p.error("name a section (or all); --list shows them")
  try:
    if "=" in args.section:
      if args.robots:
        raise ValueError(f"--robots {args.robots!r} with PLAN items {args.section!r}: the "
                         "items name each robot's sections; give one or the other")
      sections, robots = parse_items(args.section, ROBOTS)
    else:
      sections = get_sections(args.section)
      robots = [r.strip() for r in args.robots.split(",")] if args.robots else None
      bad = [r for r in robots or [] if r not in ROBOTS]
      if bad:
        raise ValueError(f"unknown robot(s) {bad}; robots: {list(ROBOTS)}")
    if args.max_minutes is not None and not args.max_minutes > 0:
      raise ValueError(f"--max-minutes must be > 0, got {args.max_minutes}")
    s = settings_from_args(args, log=lambda m: print(m, flush=True))
    only = None if args.conditions is None else tuple(
        n.strip() for n in args.conditions.split(",") if n.strip())
    check_conditions(sections, robots, s.config.total_steps, only)
    if args.timings_from is not None and not args.plan:
      raise ValueError(f"--timings-from {args.timings_from!r} is for --plan's estimates: "
                       "give --plan too")
    if args.timings_from is not None and not os.path.isdir(os.path.join(args.timings_from,
                                                                         "runs")):
      raise ValueError(f"--timings-from {args.timings_from!r}: no runs/ folder there (the "
                       "GPU timings are read from DIR/runs/<robot>/<run>/timing.json)")
  except ValueError as e:
    p.error(str(e))
  if args.plan:
    print(describe(sections, robots, s, only=only, timings_from=args.timings_from))
    return 0
  command = "python -m envdesign_jax.study " + " ".join(
      shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))
  wrote = f"wrote {', '.join(f'{s.out}/{sec.name}' for sec in sections)} and {s.out}/STUDY.md"
  try:
    run_sections(sections, robots, s, command, train=not args.report_only, only=only)
  except ProgramsFailed as e:
    print(f"{wrote}; these programs failed (their errors above): {e}", file=sys.stderr)
    return 1
  print(wrote)
  return 0


if __name__ == "__main__":
  sys.exit(main())

"""A section's outputs under <out>/<section>/: curves.csv (tidy, every run), figure.png (one
panel per robot, mean and 95 % bootstrap band over seeds per condition), table.md / table.csv
(final test return = mean of the last 3 evaluations, and the area under the curve, mean and 95 %
CI over seeds), findings.json (each condition against the section's reference), README.md
(how it was made, what is missing); and <out>/STUDY.md from every section's findings."""
from __future__ import annotations

import datetime
import json
import os

import jax
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from envdesign_jax import stats
from envdesign_jax.run import run_info
from envdesign_jax.run.files import replace_file
from envdesign_jax.stats import LAST, LEVEL, format_ci
from envdesign_jax.study.generalisation import generalisation_lines, generalisation_markdown

CURVE_COLUMNS = ("seed", "env_steps", "test_return", "test_return_std", "test_length",
                 "train_return", "condition")
MIN_SEEDS = 3       # fewer seeds: a finding states the gap but no direction


def commit() -> str:
  """``<sha>`` (and whether dirty) of the code this runs from, as run_info.json records it
  (run_info.source_state: the checkout the package was imported from, as it was then, else
  $ENVDESIGN_COMMIT)."""
  g = run_info.source_state()
  if g["commit"] is None:
    return f"unknown (no git checkout; set ${run_info.COMMIT_ENV})"
  if g["checkout"] is None:
    return f"{g['commit']} (given by ${run_info.COMMIT_ENV}; no git checkout)"
  return _commit_text(g)


def _commit_text(g: dict) -> str:
  """A git record's sha, whether it was dirty, and the $ENVDESIGN_COMMIT of the call where
  that named another commit (run_info.git_state's "given")."""
  return (g.get("commit") or "unknown") \
      + (" (dirty: uncommitted changes)" if g.get("dirty") else "") \
      + (f" (the call's ${run_info.COMMIT_ENV}: {g['given']})" if g.get("given") else "")


def provenance(out: str, status: list[dict]) -> dict:
  """{"commits", "devices"}: what trained the section's runs, from their run folders'
  run_info.json (every call that trained them, in order); {} when no folder has one. The code
  and the machine writing the report may be others (a --report-only call, a rerun after a
  commit, results collected from a GPU)."""
  commits, devices = [], []
  for folder in dict.fromkeys(r["folder"] for r in status if r.get("folder")):
    for rec in run_info.read(os.path.join(out, folder)):
      commits.append(_commit_text(rec.get("git") or {}))
      devices += [f"{d['platform']}:{d['kind']}" for d in rec.get("devices", [])]
  if not commits:
    return {}
  return {"commits": list(dict.fromkeys(commits)), "devices": list(dict.fromkeys(devices))}


def finished_curves(curves: pd.DataFrame) -> pd.DataFrame:
  """The rows of finished runs with a finite test return (what tables and findings use)."""
  if curves.empty:
    return curves
  ok = curves[curves["finished"].astype(bool)]
  bad = ok.groupby(["robot", "condition"])["test_return"].transform(lambda x: ~np.isfinite(x).all())
  return ok[~bad.astype(bool)]


def table(curves: pd.DataFrame) -> pd.DataFrame:
  """stats.summary_table by robot and condition of the finished runs."""
  done = finished_curves(curves)
  if done.empty:
    return pd.DataFrame()
  return stats.summary_table(done, by=("robot", "condition"), last=LAST, level=LEVEL)


def table_markdown(t: pd.DataFrame) -> str:
  if t.empty:
    return "No condition has finished yet.\n"
  lines = [f"| robot | condition | seeds | final test return, mean [{LEVEL:.0%} CI] | "
           f"area under the curve, mean [{LEVEL:.0%} CI] |", "|---|---|---:|---:|---:|"]
  for r in t.itertuples():
    lines.append(f"| {r.robot} | {r.condition} | {r.n_seeds} | "
                 f"{format_ci(r.final, r.final_lo, r.final_hi)} | "
                 f"{format_ci(r.auc, r.auc_lo, r.auc_hi)} |")
  return "\n".join(lines) + "\n"


def findings(curves: pd.DataFrame, reference: str, section: str) -> list[dict]:
  """Each finished condition against ``reference`` on the same robot, paired by seed (the same
  seeds everywhere): the mean difference of final return and of AUC over the common seeds and
  their bootstrap CIs (stats.bootstrap_ci of the per-seed differences)."""
  done = finished_curves(curves)
  if done.empty:
    return []
  scores = stats.per_seed_scores(done, by=("robot", "condition"), last=LAST)
  out = []
  for robot, g in scores.groupby("robot", sort=False):
    ref = g[g.condition == reference].set_index("seed")
    if ref.empty:
      continue
    for cond, h in g[g.condition != reference].groupby("condition", sort=False):
      h = h.set_index("seed")
      seeds = sorted(set(h.index) & set(ref.index))
      f = {"section": section, "robot": robot, "condition": cond, "reference": reference,
           "n_seeds": len(seeds), "env_steps": int(done[(done.robot == robot) &
                                                       (done.condition == cond)].env_steps.max())}
      for m in ("final", "auc"):
        d = h.loc[seeds, m].to_numpy() - ref.loc[seeds, m].to_numpy()
        f[m], f[m + "_lo"], f[m + "_hi"] = stats.bootstrap_ci(d, level=LEVEL)
      out.append(f)
  return out


def finding_line(f: dict) -> str:
  """One sentence: which ends higher and which learns faster, by how much, with the CI (with
  fewer than MIN_SEEDS seeds only the gaps: a bootstrap over 1-2 seeds says nothing)."""
  head = f"{f['robot']}: **{f['condition']}** vs {f['reference']}: "
  tail = f"; {f['n_seeds']} seeds, {f['env_steps']} env steps"
  if f["n_seeds"] < MIN_SEEDS:
    return (head + f"final test return {f['final']:+.1f}, area under the curve "
            f"{f['auc']:+.1f} (too few seeds to tell a direction)" + tail)

  def say(m, up, down, same):
    d, lo, hi = f[m], f[m + "_lo"], f[m + "_hi"]
    word = up if lo > 0 else down if hi < 0 else same
    return f"{word} ({d:+.1f}, {LEVEL:.0%} CI {lo:+.1f} to {hi:+.1f})"
  end = say("final", "ends higher", "ends lower", "ends no differently")
  speed = say("auc", "learns faster", "learns slower", "learns no faster or slower")
  return head + f"{end} in final test return, {speed} by the area under the curve" + tail


def figure(curves: pd.DataFrame, path: str, title: str) -> list[str]:
  """One panel per robot: per condition the mean test return over seeds and its 95 % band, a
  condition whose runs are not all finished labelled with where they stop ("cut at N").
  Returns the legend labels, panel by panel."""
  ok = curves[np.isfinite(curves["test_return"])] if not curves.empty else curves
  robots = list(dict.fromkeys(ok["robot"])) if not ok.empty else []
  cut = ({k for k, g in ok.groupby(["robot", "condition"]) if not g["finished"].astype(bool).all()}
         if robots and "finished" in ok.columns else set())
  labels = []
  fig = Figure(figsize=(max(6.4, 4.6 * len(robots)), 4.0))
  axes = fig.subplots(1, max(1, len(robots)), squeeze=False)[0]
  band = stats.curve_band(ok, by=("robot", "condition"), level=LEVEL) if robots else None
  for ax, robot in zip(axes, robots):
    for cond, g in band[band.robot == robot].groupby("condition", sort=False):
      n = int(g["n"].max())
      stop = f", cut at {int(g.env_steps.max())}" if (robot, cond) in cut else ""
      labels.append(f"{cond} ({n} seeds{stop})")
      ax.plot(g.env_steps, g["mean"], label=labels[-1])
      ax.fill_between(g.env_steps, g["lo"], g["hi"], alpha=0.2)
    ax.set_title(robot)
    ax.set_xlabel("env steps")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
  axes[0].set_ylabel(f"test return (mean, {LEVEL:.0%} CI over seeds)")
  fig.suptitle(title, fontsize=10)
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  return labels


# a section none of whose own programs has trained yet (its finished runs are another section's,
# the shared reference): no command of its own to name (a --report-only call is not one)
NO_COMMAND = ("none yet: no call has trained a condition of this section; its finished runs "
              "were trained for other sections (each run folder's run_info.json names the "
              "command)")


def _commands(d: str, command: str, trained: bool) -> list[str]:
  """The commands that trained this section's runs so far (findings.json keeps them), this one
  added when it trained; a --report-only call adds nothing."""
  old = []
  if os.path.isfile(os.path.join(d, "findings.json")):
    with open(os.path.join(d, "findings.json")) as f:
      old = json.load(f).get("commands", [])
  # a --report-only command that an older report recorded did not train either
  old = [c for c in old if "--report-only" not in c.split()]
  return list(dict.fromkeys(old + ([command] if trained else [])))


def _here() -> str:
  return ", ".join(f"{d.platform}:{d.device_kind}" for d in jax.devices())


def _period(info: dict, fallback: str) -> str:
  p = info.get("period")
  if p and p.get("period"):
    return (f"; gait period T = {p['period']:.4f} s (median over joints of "
            f"{[round(x, 4) for x in p['per_joint']]}, a {p['steps']}-step episode)")
  return f"; no gait period ({p['reason']}): the phase condition used {fallback}" if p else ""


def _readme(sec, status, s, commands, stage_info, t_md, gen_md, prov, gen_notes=()) -> str:
  missing = [r for r in status if r["status"] != "finished"]
  trained = (["- commit that trained the runs: " + ", ".join(prov["commits"]),
              "- device(s) that trained them: " + ", ".join(prov["devices"]),
              f"- this report: commit {commit()} on {_here()} (jax {jax.__version__})"]
             if prov else
             [f"- commit: {commit()}", f"- device(s): {_here()} (jax {jax.__version__})"])
  lines = [f"# {sec.title} (`{sec.name}`)", "", sec.about + ".", "",
           *[f"- command: `{c}`" for c in commands[-1:]],
           *[f"- earlier command: `{c}`" for c in commands[:-1]],
           *([] if commands else [f"- command: {NO_COMMAND}"]),
           *trained,
           f"- seeds: {list(s.seeds)} (the same in every condition)",
           f"- budget: {s.config.total_steps} env steps per run; TD3 settings "
           f"`{json.dumps(s.config.to_dict())}`",
           f"- written {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC",
           "", "## Status", "",
           ("Every condition finished." if not missing else
            f"{len(missing)} of {len(status)} condition(s) not finished (cut off or waiting); "
            "rerunning the command (without --conditions, which trains only the conditions "
            "it names) trains only what is missing."), "",
           "| robot | condition | status | run folder |", "|---|---|---|---|"]
  lines += [f"| {r['robot']} | {r['condition']} | {r['status']} | {r['folder']} |"
            for r in status]
  if stage_info:
    lines += ["", "## Stages", ""]
    fallback = (f"T = {s.phase_period_fallback:g} s from --phase-period-fallback"
                if s.phase_period_fallback else "none (not run)")
    for robot, info in stage_info.items():
      lines.append(f"- {robot}: baseline controller = seed {info['seed']} of "
                   f"`{info['folder']}` (highest final test return){_period(info, fallback)}")
      if "copy_final" in info:        # runner._stage_copies
        lines[-1] += (f"; this copy of the baseline ends at {info['copy_final']:.1f} (final "
                      f"test return, mean of {info['copy_seeds']} seed(s)); the table's "
                      f"baseline row is `{info['reported']}`, trained first")
      lines += [f"  - {rec['condition']}: trained from an earlier copy of the baseline, seed "
                f"{rec['seed']} of `{rec['folder']}`{_period(rec, fallback)}"
                for rec in info.get("kept", [])]
  lines += ["", "## Table", "", f"Final test return = mean of the last {LAST} evaluations "
            f"(each the mean of {s.config.eval_episodes} deterministic test episodes); area under "
            "the curve = the trapezoid of the test return over env steps / the step span (the "
            f"mean return over training); mean over seeds and {LEVEL:.0%} percentile-bootstrap "
            "CI. Finished runs only.", "", t_md]
  if gen_md or gen_notes:
    lines += ["## Generalisation", ""] + [f"- {x}" for x in gen_notes] + ([""] if gen_notes else [])
    lines += [gen_md] if gen_md else []
  lines += ["## Files", "", "curves.csv (every run, tidy), figure.png, table.md, table.csv, "
            "findings.json" + (", generalisation.csv, generalisation.md" if gen_md else "") +
            "; the run folders are under ../runs/<robot>/ (shared by the sections).", ""]
  return "\n".join(lines)


def write_section(sec, curves: pd.DataFrame, status: list[dict], s, command: str,
                  stage_info: dict | None = None, generalisation: pd.DataFrame | None = None,
                  trained: bool = True, gen_notes=()):
  """Writes the section's outputs (module docstring); ``command``: this call's command line,
  ``trained``: whether it trained (a --report-only call keeps the earlier commands' record);
  ``gen_notes``: lines on the cross-test (runner._generalisation: the draw of its test
  starts, and every finished run folder it could not read)."""
  d = os.path.join(s.out, sec.name)
  os.makedirs(d, exist_ok=True)
  curves.to_csv(os.path.join(d, "curves.csv"), index=False)
  figure(curves, os.path.join(d, "figure.png"),
         f"{sec.title}: TD3 test return ({len(s.seeds)} seeds, {s.config.total_steps} env steps)")
  t = table(curves)
  t.to_csv(os.path.join(d, "table.csv"), index=False)
  t_md = table_markdown(t)
  with open(os.path.join(d, "table.md"), "w") as f:
    f.write(t_md)
  cross = sec.generalisation if generalisation is not None else None
  gen_md = generalisation_markdown(generalisation, cross) if cross else ""
  if gen_md:
    with open(os.path.join(d, "generalisation.md"), "w") as f:
      f.write(gen_md)
  fs = findings(curves, sec.reference, sec.name)
  commands = _commands(d, command, trained)
  prov = provenance(s.out, status)
  with open(os.path.join(d, "findings.json"), "w") as f:
    json.dump({"section": sec.name, "title": sec.title, "budget": s.config.total_steps,
               "seeds": list(s.seeds),
               "commit": ", ".join(prov["commits"]) if prov else commit(),
               "devices": prov.get("devices", []),
               "command": commands[-1] if commands else None,
               "commands": commands,
               "findings": fs, "lines": [finding_line(x) for x in fs] +
               ([f"{x} (generalisation)" for x in generalisation_lines(generalisation, cross)]
                if cross else []),
               "missing": [f"{r['robot']} {r['condition']}: {r['status']}" for r in status
                           if r["status"] != "finished"]}, f, indent=2)
  with open(os.path.join(d, "README.md"), "w") as f:
    f.write(_readme(sec, status, s, commands, stage_info, t_md, gen_md, prov,
                    list(gen_notes)))


def write_study(out: str):
  """<out>/STUDY.md: every section's finding lines (from its findings.json)."""
  parts = ["# The study: findings by section", "",
           "Written by `python -m envdesign_jax.study` from each section's findings.json: each "
           "condition against the section's reference on the same robot, the mean over seeds of "
           "the per-seed difference (same seeds) in final test return and in area under the "
           f"curve, with its {LEVEL:.0%} bootstrap CI; 'ends higher' / 'learns faster' only where "
           "the CI excludes 0. The budget is stated on every line.", ""]
  for name in sorted(os.listdir(out)) if os.path.isdir(out) else []:
    path = os.path.join(out, name, "findings.json")
    if not os.path.isfile(path):
      continue
    with open(path) as f:
      fj = json.load(f)
    # every command that trained, in order (findings.json from before "commands": its one)
    commands = fj.get("commands", [fj["command"]] if fj.get("command") else [])
    parts += [f"## {fj['title']} (`{name}`)", "",
              f"{len(fj['seeds'])} seeds x {fj['budget']} env steps; commit {fj['commit']}; "
              + (f"on {', '.join(fj['devices'])}; " if fj.get("devices") else "")
              + (", then ".join(f"`{c}`" for c in commands) or f"command: {NO_COMMAND}"), ""]
    parts += [f"- {line}" for line in fj["lines"]] or ["- no finished comparison yet"]
    parts += [f"- missing: {m}" for m in fj["missing"]]
    parts.append("")
  os.makedirs(out, exist_ok=True)
  replace_file(os.path.join(out, "STUDY.md"), lambda f: f.write("\n".join(parts)))

"""The study's sections: for each, its robots and conditions as in the paper (Reda et al. 2020,
../shared/reference/study.md, issue 14), and the one condition the others are compared with.

A condition's ``options`` are what run.sweep takes (static env options, static TD3 fields,
traced env factors, ``eval_<factor>``, traced agent fields); ``curriculum`` maps a traced factor
to a schedule's text (curriculum.parse); ``representation`` names a trained actor. Two values
stand for what a previous stage gives: ``PERIOD`` (the phase period estimated from the trained
baseline's gait) and ``BASELINE`` (the baseline's trained actor as a frozen representation).

Budget-dependent times (the curricula) are given as fractions of the run's env steps, so that
a reduced budget keeps the paper's proportions (Walker2D PD: kappa 0.3 for the first 18 % =
180k of 1M env steps).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

from envdesign_jax.study.generalisation import ISD, CrossTest

PERIOD = "<estimated from the baseline's gait>"
BASELINE = "<the baseline's trained actor>"


@dataclasses.dataclass(frozen=True)
class Condition:
  """One condition of a section on one robot: its name in figures and tables and what it sets."""

  name: str
  options: dict = dataclasses.field(default_factory=dict)
  curriculum: dict = dataclasses.field(default_factory=dict)
  representation: str | None = None

  @property
  def stage(self) -> int:
    """1: trains at once; 2: needs the section's trained baseline first."""
    return 2 if PERIOD in self.options.values() or self.representation == BASELINE else 1


@dataclasses.dataclass(frozen=True)
class Section:
  """A section of the study: ``build(robot, budget) -> [Condition]`` (budget in env steps),
  the robots it runs by default, the reference condition every other is compared with."""

  name: str
  title: str
  robots: tuple[str, ...]
  reference: str
  build: Callable[[str, int], list[Condition]]
  about: str
  generalisation: CrossTest | None = None   # its fixed-value policies tested on every value

  def conditions(self, robot: str, budget: int) -> list[Condition]:
    conds = self.build(robot, budget)
    names = [c.name for c in conds]
    if len(set(names)) != len(names) or self.reference not in names:
      raise AssertionError(f"section {self.name}: bad condition names {names}")
    return conds


# each fixed-lambda policy run on the original robot: a policy trained on a stronger robot earns
# more there, so its own curve does not tell whether it is a better policy for the original
TORQUE = CrossTest("torque_scale", "lambda", 1.0, "lambda = 1", lines=("at_reference",))

ALL_ROBOTS = ("hopper", "walker2d", "halfcheetah", "ant", "humanoid")


def _g(x: float) -> str:
  return f"{x:g}"


def _isd(robot, budget):
  kappas = (0, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 1) if robot in ("hopper", "walker2d") else (0, 1)
  return [Condition(f"kappa={_g(k)}", {"kappa": float(k)}) for k in kappas]


def _representation(robot, budget):
  conds = [Condition("baseline")]
  if robot in ("hopper", "halfcheetah"):
    conds.append(Condition("phase", {"phase": True, "extra_dims": 2, "phase_period": PERIOD}))
  if robot in ("humanoid", "walker2d"):
    conds.append(Condition("joint positions", {"joint_positions": True}))
  if robot in ("ant", "halfcheetah", "hopper", "walker2d"):
    conds.append(Condition("no contacts", {"contact_flags": 0.0}))   # traced: beside baseline
    conds.append(Condition("pre-trained", representation=BASELINE))
  return conds


def _control_frequency(robot, budget):
  # AR 2-4 held by the program (max_repeat: the repeat is a traced count, td3.repeat), so the
  # three train as ONE program; AR = 1 is the baseline run every section shares. Runs of the
  # static form (an env of action_repeat k) are found for them too (jobs.static_form).
  return [Condition("AR=1")] + [Condition(f"AR={k}", {"max_repeat": 4, "repeat": k})
                                for k in (2, 3, 4)]


def _termination(robot, budget):
  return [Condition("time limit terminal"),
          Condition("infinite bootstrap", {"infinite_bootstrap": True})]


def _action_space(robot, budget):
  pd = Condition("PD", {"control": "pd", "expl_noise": 0.2})
  if robot == "walker2d":       # the paper: kappa 0.3 for 180k interactions, then the default
    at = int(round(0.18 * budget))
    pd = dataclasses.replace(pd, curriculum={"kappa": f"step:0.3:0:{at}"})
  return [Condition("torque"), pd]


def _survival_bonus(robot, budget):
  return [Condition(f"bonus={b}", {"survival_bonus": float(b), "eval_survival_bonus": 0.0})
          for b in (0, 1, 5)]


def _torque_limits(robot, budget):
  conds = [Condition(f"lambda={_g(x)}", {"torque_scale": x}) for x in (0.6, 0.8, 1.0, 1.2, 1.6)]
  half = budget // 2
  conds.append(Condition("torque curriculum 1.6->1",
                         curriculum={"torque_scale": f"linear:1.6:1:0:{half}"}))
  # tested at kappa = 0 like the reference and the ISD curriculum: one test distribution
  conds.append(Condition("kappa=1", {"kappa": 1.0, "eval_kappa": 0.0}))
  conds.append(Condition("ISD curriculum kappa 1->0", curriculum={"kappa": f"linear:1:0:0:{half}"}))
  return conds


SECTIONS = {s.name: s for s in (
    Section("isd", "Initial-state distribution", ("hopper", "walker2d", "ant", "halfcheetah"),
            "kappa=0", _isd,
            "joints ~ U(kappa lo, kappa hi) of each joint's range at reset (kappa = 0: the "
            "original U(-0.1, 0.1)); the generalisation table tests every kappa-trained policy "
            "and the kappa = 0 policy on every kappa", generalisation=ISD),
    Section("representation", "State representation",
            ("hopper", "halfcheetah", "walker2d", "ant", "humanoid"), "baseline",
            _representation,
            "phase (sin, cos of 2 pi t / T fed to every layer, T estimated from the trained "
            "baseline's gait; Hopper, HalfCheetah), Cartesian joint positions appended "
            "(Humanoid, Walker2D), contact flags removed (read as 0, the networks sized to the "
            "rest: contact_flags = 0, trained beside the baseline), and the trained baseline "
            "actor without its output layer, frozen, as the state of a new run"),
    Section("control_frequency", "Control frequency", ALL_ROBOTS, "AR=1", _control_frequency,
            "each action held for AR env steps (one gradient step per agent step); the budget "
            "is counted in env steps"),
    Section("termination", "Episode termination", ("hopper", "walker2d", "halfcheetah", "ant"),
            "time limit terminal", _termination,
            "a time-limit ending treated as terminal (target r) or bootstrapped (target "
            "r + gamma Q(s')); falls stay terminal"),
    Section("action_space", "Action space", ("hopper", "walker2d", "halfcheetah"), "torque",
            _action_space,
            "torques (default) or PD targets within each joint's range, exploration noise 0.2 "
            "for PD; Walker2D PD first trained at kappa = 0.3 for the first 18 % of the budget "
            "(180k of 1M interactions), then on the default"),
    Section("survival_bonus", "Survival bonus", ("walker2d",), "bonus=1", _survival_bonus,
            "the alive reward's positive value 0, 1 or 5 in training; every policy is tested "
            "without the bonus (the curves are bonus-free returns)"),
    Section("torque_limits", "Torque limits and curricula", ("hopper", "walker2d"), "lambda=1",
            _torque_limits,
            "every torque limit times lambda; a torque-limit curriculum from 1.6 to 1 and an "
            "ISD curriculum from kappa 1 to 0 (linear over the first half of the budget), "
            "against the fixed conditions (the paper discusses these but shows no TD3 runs); "
            "every policy, the fixed kappa = 1 one included, is tested at kappa = 0; the "
            "cross-test runs every fixed-lambda policy on every lambda, the original robot "
            "(lambda = 1) included", generalisation=TORQUE),
)}


def get_sections(text: str) -> list[Section]:
  """Sections by comma-separated names, or ``all``; a clear error naming an unknown one."""
  names = list(SECTIONS) if text == "all" else [t.strip() for t in text.split(",") if t.strip()]
  bad = [n for n in names if n not in SECTIONS]
  if bad or not names:
    raise ValueError(f"unknown section(s) {bad or [text]}; sections: {list(SECTIONS)} or all")
  return [SECTIONS[n] for n in names]


def robots_for(sec: Section, robots) -> list[str]:
  """The robots a call runs ``sec`` on: ``robots`` (one list for every section, or
  {section name: robots} from PLAN items, parse_items), else the section's own."""
  if isinstance(robots, dict):
    return list(robots.get(sec.name, ()))
  return list(robots or sec.robots)


def wanted(only, robot: str, name: str) -> bool:
  """Whether condition ``name`` of ``robot`` trains in a call given ``only``
  (runner.check_conditions' names; None: every condition): a name alone stands for that
  condition on every robot, ROBOT:NAME for it on that robot only."""
  return only is None or name in only or f"{robot}:{name}" in only


def parse_items(text: str, known_robots) -> tuple[list[Section], dict[str, list[str]]]:
  """``"robot=section,section robot=section ..."`` (experiments/gpu/study.sh's PLAN) as (the
  sections in the order first named, {section name: its robots}): one call trains every item,
  so that a program compiles while the one before it trains across robots too (run.ahead)."""
  by_sec: dict[str, list[str]] = {}
  for item in text.split():
    robot, eq, names = item.partition("=")
    if not eq or not robot or not names:
      raise ValueError(f"PLAN item {item!r}: expected ROBOT=SECTION[,SECTION...]")
    if robot not in known_robots:
      raise ValueError(f"PLAN item {item!r}: unknown robot {robot!r}; robots: "
                       f"{list(known_robots)}")
    for sec in get_sections(names):
      mine = by_sec.setdefault(sec.name, [])
      if robot in mine:
        raise ValueError(f"PLAN item {item!r}: {robot} {sec.name} is named twice")
      mine.append(robot)
  if not by_sec:
    raise ValueError(f"no PLAN items in {text!r}: expected ROBOT=SECTION[,SECTION...] ...")
  return [SECTIONS[n] for n in by_sec], by_sec


"""The study's plan: sections and their conditions, the canonical jobs (a run asked for by
several sections is one job), the grouping into programs (one per static config), folder names.
No training here."""
from __future__ import annotations

import dataclasses

import pytest

from envdesign_jax.study import SECTIONS, get_sections
from envdesign_jax.study.jobs import fit_to_repeat, folder_name, group_jobs, make_job
from envdesign_jax.td3 import TD3Config

BASE = TD3Config()            # the paper's settings: 1M env steps, eval every 5000


def _jobs(names, robot, budget=1_000_000):
  out = {}
  for sec in get_sections(names):
    for c in sec.conditions(robot, budget):
      if c.stage == 1:
        out[(sec.name, c.name)] = make_job(robot, c, BASE)
  return out


def test_sections_and_their_conditions_follow_the_paper():
  assert list(SECTIONS) == ["isd", "representation", "control_frequency", "termination",
                            "action_space", "survival_bonus", "torque_limits"]
  isd = SECTIONS["isd"]
  assert [c.name for c in isd.conditions("hopper", 10)] == [
      "kappa=0", "kappa=0.2", "kappa=0.3", "kappa=0.4", "kappa=0.5", "kappa=0.6", "kappa=0.7",
      "kappa=1"]
  assert [c.name for c in isd.conditions("ant", 10)] == ["kappa=0", "kappa=1"]
  rep = {r: [c.name for c in SECTIONS["representation"].conditions(r, 10)]
         for r in ("hopper", "humanoid")}
  assert rep == {"hopper": ["baseline", "phase", "no contacts", "pre-trained"],
                 "humanoid": ["baseline", "joint positions"]}
  assert [c.stage for c in SECTIONS["representation"].conditions("hopper", 10)] == [1, 2, 1, 2]
  pd = SECTIONS["action_space"].conditions("walker2d", 1_000_000)[1]
  assert pd.curriculum == {"kappa": "step:0.3:0:180000"} and pd.options["expl_noise"] == 0.2
  assert SECTIONS["action_space"].conditions("hopper", 10)[1].curriculum == {}
  with pytest.raises(ValueError, match="unknown section.*'nope'"):
    get_sections("isd,nope")
  assert len(get_sections("all")) == 7


def test_one_run_asked_for_by_several_sections_is_one_job():
  """kappa = 0, lambda = 1, a time-limit ending terminal and AR = 1 are all the default run."""
  jobs = _jobs("isd,termination,torque_limits,control_frequency,action_space", "hopper")
  base = {jobs[k] for k in [("isd", "kappa=0"), ("termination", "time limit terminal"),
                            ("torque_limits", "lambda=1"), ("control_frequency", "AR=1"),
                            ("action_space", "torque")]}
  assert len(base) == 1 and base.pop().traced == ()
  # torque_limits' fixed kappa = 1 is tested at kappa = 0 (as its reference and the ISD
  # curriculum are), so it is not the ISD section's kappa = 1 run (tested at kappa = 1)
  assert jobs[("isd", "kappa=1")].traced == (("kappa", 1.0),)
  assert jobs[("torque_limits", "kappa=1")].traced == (("eval_kappa", 0.0), ("kappa", 1.0))
  # a value that is the robot's default is dropped: Humanoid's own survival bonus is 2
  sb = SECTIONS["survival_bonus"].conditions("walker2d", 10)[1]
  assert make_job("walker2d", sb, BASE).traced == (("eval_survival_bonus", 0.0),)
  two = dataclasses.replace(sb, options={"survival_bonus": 2.0})
  assert make_job("humanoid", two, BASE).traced == ()


def test_grouping_puts_conditions_of_one_static_config_in_one_program():
  jobs = _jobs("isd,termination,torque_limits,control_frequency", "hopper")
  groups = group_jobs(list(jobs.values()))
  sizes = [len(g) for g in groups]
  # default: 8 kappas (kappa 0 the baseline) + infinite bootstrap + 4 other lambdas + kappa 1
  # tested at 0 + the two curricula (traced schedules); then AR = 2, 3, 4: one held program
  # (max_repeat, the repeat traced)
  assert sizes == [8 + 1 + 4 + 1 + 2, 3]
  assert groups[0][0].traced == ()                    # the baseline is condition 0
  assert (("curriculum_torque_scale", "linear:1.6:1.0:0.0:500000.0"),) in \
      [j.traced for j in groups[0]]
  assert (("curriculum_kappa", "linear:1.0:0.0:0.0:500000.0"),) in [j.traced for j in groups[0]]
  assert {j.static_env for g in groups for j in g} == {()}
  assert [j.traced for j in groups[1]] == [(("repeat", float(k)),) for k in (2, 3, 4)]
  assert all(len({(j.static_env, j.static_agent) for j in g}) == 1 for g in groups)
  names = [folder_name(g, BASE, range(10)) for g in groups]
  assert len(set(names)) == len(names) and names[0].startswith("default-")
  assert names == [folder_name(g, BASE, range(10)) for g in group_jobs(list(jobs.values()))]
  assert folder_name(groups[0], BASE, range(5)) != names[0]        # other seeds: other run


def test_action_repeat_3_gets_step_counts_it_divides():
  """AR 3 with policy_freq 2: every count a multiple of 6, the same 200 evaluations."""
  over = fit_to_repeat(BASE, 3)
  assert over == {"eval_every": 4998, "start_steps": 24996, "total_steps": 200 * 4998}
  assert fit_to_repeat(BASE, 2) == {} and fit_to_repeat(BASE, 4) == {}
  ar3 = dataclasses.replace(SECTIONS["control_frequency"].conditions("hopper", 10)[2],
                            options={"action_repeat": 3})       # the static form
  cfg = make_job("hopper", ar3, BASE).config(BASE)
  assert (cfg.total_steps, cfg.eval_every, cfg.start_steps) == (999_600, 4998, 24996)

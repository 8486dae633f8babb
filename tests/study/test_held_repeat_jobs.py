"""control_frequency's AR 2-4 are one held program (TD3Config.max_repeat, the repeat traced), and
the runs trained before it existed (an env of action_repeat k, the step counts fitted to k) are
still found for those conditions, as are folders whose config.json predates the new TD3 fields;
so are the "no contacts" runs of the env option contacts=False, trained before contact_flags was
a traced switch: nothing already trained is trained again."""
from __future__ import annotations

import dataclasses
import json
import os

import pytest

from envdesign_jax.study import SECTIONS
from envdesign_jax.study.jobs import (
    fit_to_repeat,
    group_jobs,
    job_curves,
    locate,
    make_job,
    static_form,
)
from envdesign_jax.td3 import TD3Config

TINY = TD3Config(total_steps=400, start_steps=200, eval_every=200)
SEEDS = (0, 1)
OLD_FIELDS = ("max_repeat", "repeat")          # TD3 fields a record of before 2026-12-22 lacks


def _conds():
  return {c.name: c for c in SECTIONS["control_frequency"].conditions("hopper", 400)}


def _folder(root, name, td3: dict, env_kwargs: dict, conditions: list[dict], labels: list[str],
            n_evals=3, every=200):
  d = os.path.join(root, "runs", "hopper", name)
  os.makedirs(d)
  record = {"robot": "hopper", "td3": td3, "seeds": list(SEEDS), "env_kwargs": env_kwargs,
            "eval_kwargs": {}, "curriculum": {}, "representation": None,
            "conditions": conditions}
  with open(os.path.join(d, "config.json"), "w") as f:
    json.dump(record, f)
  with open(os.path.join(d, "curves.csv"), "w") as f:
    f.write("env_steps,seed,condition,test_return\n")
    f.write("".join(f"{every * i},{s},{c},{10 * j + s}\n" for i in range(n_evals)
                    for j, c in enumerate(labels) for s in SEEDS))
  return d


def _old(cfg: TD3Config) -> dict:
  return {k: v for k, v in cfg.to_dict().items() if k not in OLD_FIELDS}


def test_ar_2_to_4_are_one_held_program_beside_the_shared_baseline():
  jobs = [make_job("hopper", c, TINY) for c in _conds().values()]
  groups = group_jobs(jobs)
  assert [len(g) for g in groups] == [1, 3]
  base, held = groups
  assert base[0].static_env == base[0].static_agent == base[0].traced == ()   # the baseline
  assert {j.static_agent for j in held} == {(("max_repeat", 4),)}
  assert [j.traced for j in held] == [(("repeat", float(k)),) for k in (2, 3, 4)]
  # no fitted step counts: the held program evaluates every eval_every env steps at any AR
  assert held[1].config(TINY).eval_every == 200


def test_the_static_form_of_a_held_job_is_the_run_trained_before():
  ar3 = make_job("hopper", _conds()["AR=3"], TINY)
  old = static_form(ar3, TINY)
  assert old.static_env == (("action_repeat", 3),) and old.traced == ()
  assert dict(old.static_agent) == fit_to_repeat(TINY, 3) == {
      "eval_every": 198, "start_steps": 198, "total_steps": 396}
  assert static_form(make_job("hopper", _conds()["AR=1"], TINY), TINY) is None


def test_runs_of_the_static_form_and_old_records_are_found_and_read(tmp_path):
  c = _conds()
  fitted = dataclasses.replace(TINY, **fit_to_repeat(TINY, 3))
  base = _folder(tmp_path, "default-x", _old(TINY), {}, [{}], ["default"])
  ar2 = _folder(tmp_path, "action_repeat=2-x", _old(TINY), {"action_repeat": 2}, [{}],
                ["default"])
  ar3 = _folder(tmp_path, "action_repeat=3-x", _old(fitted), {"action_repeat": 3}, [{}],
                ["default"], every=198)
  held = _folder(tmp_path, "max_repeat=4-x", dataclasses.replace(TINY, max_repeat=4).to_dict(),
                 {}, [{"repeat": 4.0}], ["repeat=4.0"])
  # AR = 4 of both forms, finished: the job's own (held) form is taken, though listed second
  _folder(tmp_path, "action_repeat=4-x", _old(TINY), {"action_repeat": 4}, [{}], ["default"])
  want = {"AR=1": base, "AR=2": ar2, "AR=3": ar3, "AR=4": held}
  for name, path in want.items():
    job = make_job("hopper", c[name], TINY)
    f = locate(job, str(tmp_path), TINY, SEEDS)
    assert f is not None and f.path == path and f.finished, name
    rows = job_curves(job, f)
    assert len(rows) == 3 * len(SEEDS) and set(rows.test_return) == {0.0, 1.0}, name
  # another seed set or other step counts are other runs
  assert locate(make_job("hopper", c["AR=2"], TINY), str(tmp_path), TINY, (0, 1, 2)) is None
  other = dataclasses.replace(TINY, batch_size=64)
  assert locate(make_job("hopper", c["AR=3"], other), str(tmp_path), other, SEEDS) is None


def test_a_held_policy_is_not_filmed_beside_an_original_that_acts_every_step():
  from envdesign_jax.render import check_side_by_side
  check_side_by_side({"env_kwargs": {}, "eval_factors": {}, "action_repeat": 1})
  with pytest.raises(ValueError, match=r"env option action_repeat=2 differs from the PyBullet "
                                       r"original's 1"):
    check_side_by_side({"env_kwargs": {}, "eval_factors": {}, "action_repeat": 2})


def test_no_contacts_runs_of_the_static_env_option_are_found(tmp_path):
  conds = {c.name: c for c in SECTIONS["representation"].conditions("hopper", 400)}
  job = make_job("hopper", conds["no contacts"], TINY)
  assert job.traced == (("contact_flags", 0.0),) and job.static_env == ()
  old = static_form(job, TINY)
  assert old.static_env == (("contacts", False),) and old.traced == ()
  assert static_form(make_job("hopper", conds["baseline"], TINY), TINY) is None

  base = _folder(tmp_path, "default-x", _old(TINY), {}, [{}], ["default"])
  static = _folder(tmp_path, "contacts=False-x", _old(TINY), {"contacts": False}, [{}],
                   ["default"])
  f = locate(job, str(tmp_path), TINY, SEEDS)
  assert f is not None and f.path == static and f.condition_index(job) == 0
  rows = job_curves(job, f)
  assert len(rows) == 3 * len(SEEDS) and set(rows.test_return) == {0.0, 1.0}
  # the baseline is not taken for a run without contacts, nor that run for the baseline
  f = locate(make_job("hopper", conds["baseline"], TINY), str(tmp_path), TINY, SEEDS)
  assert f.path == base
  # both forms finished: the traced one (beside its baseline) is taken
  both = _folder(tmp_path, "default-y", TINY.to_dict(), {}, [{}, {"contact_flags": 0.0}],
                 ["default", "contact_flags=0.0"])
  f = locate(job, str(tmp_path), TINY, SEEDS)
  assert f.path == both and f.condition_index(job) == 1
  rows = job_curves(job, f)
  assert len(rows) == 3 * len(SEEDS) and set(rows.test_return) == {10.0, 11.0}

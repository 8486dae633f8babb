"""A run folder records the physics it was trained on ("asset": robots.asset_digest of
assets/<robot>.xml), so that a fix of an asset (PARITY.md note I gave the Humanoid three Newton
iterations) tells the runs before it from those after: a folder of other physics is not
resumed, not found finished by the study and not reported, and a new one gets another name."""
from __future__ import annotations

import json
import os
import subprocess
import warnings

import pytest

from envdesign_jax.policy import policy_env
from envdesign_jax.robots import ROBOTS, asset_digest, env_asset, get_robot, mjcf_digest
from envdesign_jax.run.folder import check_identity, identity_diff, write_record
from envdesign_jax.run.programs import pretrained_representation
from envdesign_jax.study import SECTIONS, jobs
from envdesign_jax.study.estimate import gpu_timings
from envdesign_jax.study.jobs import folder_name, locate, make_job
from envdesign_jax.study.plan import describe
from tests.helpers.study_folders import SEEDS, TINY, settings
from tests.helpers.study_folders import run_folder as _folder
from tests.helpers.toy_envs import make_toy
from tests.study.test_estimate_kinds import _timed
from tools import stamp_asset_digest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MODEL = """<mujoco model="m">
  <option timestep="0.004" iterations="3" ls_iterations="4"/>
  <worldbody>
    <body name="torso" pos="0 0 1">
      <joint name="root" type="free"/>
      <geom type="capsule" size="0.05 0.2" mass="3.5"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_the_digest_keeps_comments_layout_and_attribute_order_out():
  base = mjcf_digest(MODEL)
  assert len(base) == 12 and int(base, 16) >= 0
  commented = MODEL.replace("<worldbody>", "<!-- why: PARITY.md note I -->\n  <worldbody>")
  reindented = "\n".join(line.strip() for line in MODEL.splitlines())
  reordered = MODEL.replace('iterations="3" ls_iterations="4"', 'ls_iterations="4" iterations="3"')
  assert {mjcf_digest(t) for t in (commented, reindented, reordered)} == {base}


@pytest.mark.parametrize("old, new", [('iterations="3"', 'iterations="1"'),
                                      ('mass="3.5"', 'mass="3.50001"'),
                                      ('type="free"', 'type="hinge"'),
                                      ('<joint name="root" type="free"/>', '')])
def test_the_digest_changes_with_any_value_or_element(old, new):
  assert mjcf_digest(MODEL.replace(old, new)) != mjcf_digest(MODEL)


def test_the_digest_of_a_robot_is_that_of_the_file_its_envs_load():
  for robot in ROBOTS:
    with open(get_robot(robot).asset_path) as f:
      assert asset_digest(robot) == mjcf_digest(f.read())
  assert len({asset_digest(r) for r in ROBOTS}) == len(ROBOTS)
  assert asset_digest("MyEnv") is None            # an env object's label: physics not known
  with pytest.raises(ValueError, match="well-formed"):
    mjcf_digest("<mujoco><worldbody></mujoco>")


def test_an_env_object_s_asset_is_its_robot_s_and_a_toy_s_is_not_known():
  """train_run records env_asset of the env it built or was given (test_sections_run checks the
  record of a run by robot name, whose env object goes through the same call)."""
  from brax.envs.wrappers.training import EpisodeWrapper

  import envdesign_jax
  env = envdesign_jax.make("walker2d", kappa=0.3)
  assert env_asset(env) == env_asset("walker2d") == asset_digest("walker2d")
  assert env_asset(EpisodeWrapper(env, 1000, 1)) == asset_digest("walker2d")
  assert env_asset(envdesign_jax.make("humanoid")) != env_asset(env)
  assert env_asset(make_toy("point_mass")) is None and env_asset("MyEnv") is None


def test_a_folder_of_other_physics_is_refused_and_one_from_before_the_key_is_not(tmp_path):
  record = {"robot": "humanoid", "asset": asset_digest("humanoid"), "seeds": [0]}
  assert identity_diff({**record, "asset": "0123456789ab"}, record) == ["asset"]
  legacy = {k: v for k, v in record.items() if k != "asset"}
  assert identity_diff(legacy, record) == [] and identity_diff(record, legacy) == []
  (tmp_path / "config.json").write_text(json.dumps({**record, "asset": "0123456789ab"}))
  with pytest.raises(ValueError, match=r"differs in \['asset'\].*other physics"):
    check_identity(str(tmp_path), record)


def test_a_resumed_folder_from_before_the_key_is_not_stamped_with_today_s_asset(tmp_path):
  record = {"robot": "hopper", "asset": asset_digest("hopper"), "seeds": [0]}
  read = lambda: json.loads((tmp_path / "config.json").read_text())  # noqa: E731
  (tmp_path / "config.json").write_text(json.dumps({"robot": "hopper", "seeds": [0]}))
  write_record(str(tmp_path), record, resumed=True)        # its first part's physics unknown
  assert read() == {"robot": "hopper", "seeds": [0]}
  write_record(str(tmp_path), record, resumed=False)       # started over: today's asset
  assert read() == record
  write_record(str(tmp_path), record, resumed=True)        # and kept on every later call
  assert read() == record


def test_the_study_passes_over_a_finished_run_of_other_physics(tmp_path, monkeypatch):
  ref = next(c for c in SECTIONS["representation"].conditions("hopper", 400)
             if c.name == "baseline")
  job = make_job("hopper", ref, TINY)
  assert job.record(TINY, SEEDS)["asset"] == asset_digest("hopper")
  _folder(tmp_path, "default-0123abcd", 3, {**job.record(TINY, SEEDS),
                                           "asset": "0123456789ab"})
  assert locate(job, str(tmp_path), TINY, SEEDS) is None   # not finished: trains anew,
  name = folder_name([job], TINY, SEEDS)
  monkeypatch.setattr(jobs, "asset_digest", lambda robot: "0123456789ab")
  assert job.record(TINY, SEEDS)["asset"] == "0123456789ab"
  assert folder_name([job], TINY, SEEDS) != name        # another asset: another folder name
  monkeypatch.undo()
  plan = describe([SECTIONS["representation"]], ["hopper"], settings(tmp_path))
  assert "representation:baseline, representation:no contacts]: not started" in plan
  assert "not used, trained on another assets/hopper.xml" in plan
  assert "default-0123abcd (0123456789ab)" in plan
  now = _folder(tmp_path, "default-4567cdef", 3, job.record(TINY, SEEDS))
  assert locate(job, str(tmp_path), TINY, SEEDS).path == now
  assert "finished in default-4567cdef" in describe([SECTIONS["representation"]], ["hopper"],
                                                    settings(tmp_path))


def _stale(folder):
  """Gives ``folder``'s config.json another asset than today's (the superseded Humanoid's)."""
  cfg = os.path.join(folder, "config.json")
  with open(cfg) as f:
    record = json.load(f)
  with open(cfg, "w") as f:
    json.dump({**record, "asset": "ffb65b9c6e2c"}, f)


def test_plan_estimates_and_representations_take_no_run_of_another_asset(tmp_path):
  _timed(tmp_path, "humanoid", "old", 3110.0, 155.0)      # the eleventh lease's, one iteration
  _timed(tmp_path, "humanoid", "new", 5094.0, 167.0)
  assert gpu_timings(str(tmp_path)).env_us["humanoid"] == [5094.0, 3110.0]    # no key: both
  _stale(tmp_path / "runs" / "humanoid" / "old")
  t = gpu_timings(str(tmp_path))
  assert t.env_us["humanoid"] == [5094.0]
  assert t.robot_compile_s == {("humanoid", False): [167.0]}
  src = str(tmp_path / "runs" / "humanoid" / "old")
  with pytest.raises(ValueError, match=r"another assets/humanoid.xml \(asset ffb65b9c6e2c"):
    pretrained_representation(f"{src}:0@2", label="humanoid")


def test_a_policy_of_another_asset_is_replayed_with_a_warning():
  info = {"robot": "hopper", "env_kwargs": {}, "eval_factors": {},
          "run_config": {"asset": "0123456789ab"}}
  with pytest.warns(UserWarning, match=r"another assets/hopper.xml \(asset 0123456789ab"):
    policy_env(info)
  with warnings.catch_warnings():
    warnings.simplefilter("error")
    for run_config in ({"asset": asset_digest("hopper")}, {}):      # today's, or not known
      policy_env({**info, "run_config": run_config})


def _git(repo, *args):
  return subprocess.run(["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t",
                         *args], check=True, capture_output=True, text=True).stdout.strip()


def _run(root, name, calls, **record):
  d = root / name
  d.mkdir(parents=True)
  (d / "config.json").write_text(json.dumps({"robot": "hopper", "seeds": [0], **record}))
  if calls is not None:
    (d / "run_info.json").write_text(json.dumps([{"git": g} for g in calls]))
  return d


def test_stamping_reads_each_folder_s_asset_at_its_commit(tmp_path):
  repo = tmp_path / "repo"
  (repo / "assets").mkdir(parents=True)
  _git(repo, "init", "-q")
  shas, texts = [], [MODEL, MODEL.replace('iterations="3"', 'iterations="1"')]
  for text in texts:
    (repo / "assets" / "hopper.xml").write_text(text)
    _git(repo, "add", "-A")
    _git(repo, "commit", "-qm", "asset")
    shas.append(_git(repo, "rev-parse", "HEAD"))
  assert mjcf_digest(texts[0]) != mjcf_digest(texts[1])
  runs = tmp_path / "runs"
  clean = lambda c, **kw: {"commit": c, "dirty": False, "changes": [], **kw}  # noqa: E731
  a = _run(runs, "a", [clean(shas[0]), clean(shas[0])])
  b = _run(runs, "b", [{"commit": shas[0], "dirty": True, "changes": ["x"], "given": shas[1]}])
  mixed = _run(runs, "mixed", [clean(shas[0]), clean(shas[1])])
  dirty = _run(runs, "dirty", [{"commit": shas[1], "dirty": True,
                                "changes": ["assets/hopper.xml"]}])
  many = _run(runs, "many", [{"commit": shas[1], "dirty": True,
                               "changes": [f"f{i}" for i in range(20)]}])
  gone = _run(runs, "gone", [clean("f" * 40)])
  bare = _run(runs, "bare", None)
  kept = _run(runs, "kept", [clean(shas[0])], asset="given")
  assert stamp_asset_digest.main([str(runs), "--check"]) == 0      # this checkout lacks them
  assert stamp_asset_digest.main([str(runs), "--repo", str(repo), "--check"]) == 1
  assert "asset" not in json.loads((a / "config.json").read_text())
  assert stamp_asset_digest.main([str(runs), "--repo", str(repo)]) == 0
  read = lambda d: json.loads((d / "config.json").read_text())  # noqa: E731
  assert read(a)["asset"] == mjcf_digest(texts[0])
  assert read(b)["asset"] == mjcf_digest(texts[1])          # the device tree's given commit
  assert list(read(a))[:2] == ["robot", "asset"]
  for d in (mixed, dirty, many, gone, bare):
    assert "asset" not in read(d), d.name
  assert read(kept)["asset"] == "given"
  assert stamp_asset_digest.main([str(runs), "--repo", str(repo), "--check"]) == 0


def test_the_committed_runs_record_today_s_physics_and_the_superseded_do_not():
  """results/runs/ holds what the sections report (results/cpu_*/runs/ the CPU stand-ins',
  results/seeds10/runs/ the 10-seed study's): every folder there was trained on the asset the
  envs load now (tools.stamp_asset_digest gave the older ones theirs, from git);
  results/runs_superseded/ holds runs of an asset fixed since."""
  seen, res = {}, os.path.join(ROOT, "results")
  tops = [("runs", os.path.join(res, d, "runs")) for d in sorted(os.listdir(res))
          if d.startswith(("cpu_", "seeds")) and os.path.isdir(os.path.join(res, d, "runs"))]
  for kind, top in [("runs", os.path.join(res, "runs")), *tops,
                    ("runs_superseded", os.path.join(res, "runs_superseded"))]:
    for robot in sorted(os.listdir(top)):
      for name in sorted(os.listdir(os.path.join(top, robot))):
        cfg = os.path.join(top, robot, name, "config.json")
        if robot in ROBOTS and os.path.isfile(cfg):
          with open(cfg) as f:
            recorded = json.load(f).get("asset")
          seen.setdefault(kind, []).append((robot, name, recorded))
  assert len(seen["runs"]) >= 60 and len(seen["runs_superseded"]) >= 3
  assert [s for s in seen["runs"] if s[2] != asset_digest(s[0])] == []
  assert [s for s in seen["runs_superseded"] if s[2] in (None, asset_digest(s[0]))] == []

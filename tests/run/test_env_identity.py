"""A run of an env object records what the object was made with (config.json's "env":
run.programs.env_identity), so that its folder refuses a run of an object made otherwise, as a
run by robot name refuses other env_kwargs; a run by name, or of an env not of envdesign_jax,
records none."""
from __future__ import annotations

import json

import numpy as np
import pytest
from brax.envs.wrappers.training import EpisodeWrapper

import envdesign_jax
from envdesign_jax.robots import asset_digest, other_asset
from envdesign_jax.run import train_run
from envdesign_jax.run.folder import check_identity, identity_diff, write_record
from envdesign_jax.run.programs import check_env, env_identity, load_policies
from tests.helpers.runs import RUN_CFG
from tests.helpers.toy_envs import make_toy

HOPPER_03 = envdesign_jax.make("hopper", kappa=0.3, episode_length=50)


def test_an_env_object_s_identity_is_what_it_was_made_with():
  got = env_identity(HOPPER_03)
  assert got["config"] == {"robot": "hopper", "episode_length": 50, "contacts": True,
                           "joint_positions": False, "phase": False, "control": "torque",
                           "substeps": 4, "action_repeat": 1}
  # the originals' values but the one given, read off float32 to 7 digits (0.3, not 0.30000001)
  assert got["params"] == {"torque_scale": 1.0, "init_noise": 0.1, "kappa": 0.3,
                           "survival_bonus": 1.0, "pd_kp": 5.0, "pd_kd": 0.5,
                           "phase_period": 1.0, "contact_flags": 1.0}
  assert "outer" not in got
  # through a brax wrapper, with the time limit and repeat TD3 reads off it (the wrapper's own)
  wrapped = env_identity(EpisodeWrapper(HOPPER_03, 1000, 2))
  assert wrapped == {**got, "outer": {"class": "EpisodeWrapper", "episode_length": 1000,
                                      "action_repeat": 2}}
  assert env_identity("hopper") is None and env_identity(make_toy("point_mass")) is None
  # the next float32 above 1 is another env, not 1 to 7 digits
  up = float(np.nextafter(np.float32(1.0), np.float32(2.0)))
  got_up = env_identity(envdesign_jax.make("hopper", kappa=0.3, episode_length=50,
                                           torque_scale=up))["params"]["torque_scale"]
  assert got_up != 1.0 and np.float32(got_up) == np.float32(up)


def _record(env) -> dict:
  return {"robot": "LocomotionEnv", "asset": asset_digest("hopper"), "env": env_identity(env),
          "seeds": [0]}


def test_a_folder_refuses_an_env_object_made_otherwise_and_names_the_field(tmp_path):
  old = _record(envdesign_jax.make("hopper", kappa=0.5, episode_length=50))
  new = _record(HOPPER_03)
  assert identity_diff(old, new) == ["env"]
  assert identity_diff(old, {**new, "env": None}) == []         # a record from before "env"
  write_record(str(tmp_path), old, resumed=False)
  with pytest.raises(ValueError, match=r"params\.kappa folder 0\.5 vs this 0\.3") as e:
    check_identity(str(tmp_path), new)
  assert "episode_length" not in str(e.value)
  check_identity(str(tmp_path), _record(envdesign_jax.make("hopper", kappa=0.5,
                                                           episode_length=50)))


def test_an_env_object_s_run_of_another_asset_names_its_robot_and_its_file(tmp_path):
  record = {**_record(HOPPER_03), "asset": "0123456789ab"}
  assert other_asset("LocomotionEnv", record) == (
      f"another assets/hopper.xml (asset 0123456789ab; today's {asset_digest('hopper')})")
  assert other_asset("LocomotionEnv", {**record, "env": None}) is None       # not known
  write_record(str(tmp_path), record, resumed=False)
  with pytest.raises(ValueError, match=r"another assets/hopper\.xml, other physics"):
    check_identity(str(tmp_path), _record(HOPPER_03))


def test_a_run_s_policies_refuse_an_env_object_made_otherwise(tmp_path):
  """evaluate_run / load_policies / a representation take ``env``, the object the run trained
  on: another one is refused before anything loads, naming the fields."""
  record = _record(HOPPER_03)
  check_env("run", record, HOPPER_03)
  check_env("run", record, None)
  check_env("run", {**record, "env": None}, envdesign_jax.make("hopper"))   # not known
  with pytest.raises(ValueError, match=r"run trained on an env object made otherwise "
                                       r"\(params\.kappa folder 0\.3 vs this 0\.0\)"):
    check_env("run", record, envdesign_jax.make("hopper", episode_length=50))
  write_record(str(tmp_path), record, resumed=False)
  with pytest.raises(ValueError, match=r"config\.episode_length folder 50 vs this 1000"):
    load_policies(str(tmp_path), env=envdesign_jax.make("hopper", kappa=0.3))


def test_a_resumed_folder_from_before_env_keeps_none(tmp_path):
  """Its earlier part trained on an env not known: today's would misstate it."""
  write_record(str(tmp_path), {"robot": "LocomotionEnv", "seeds": [0]}, resumed=False)
  write_record(str(tmp_path), _record(HOPPER_03), resumed=True)
  with open(tmp_path / "config.json") as f:
    assert set(json.load(f)) == {"robot", "seeds"}
  write_record(str(tmp_path), _record(HOPPER_03), resumed=False)      # a fresh start keeps it
  with open(tmp_path / "config.json") as f:
    assert json.load(f)["env"]["params"]["kappa"] == 0.3


def test_train_run_of_an_env_object_records_it_and_refuses_one_made_otherwise(tmp_path):
  """train_run's record of an env object (all its identity keys as written here but "env")
  is checked before anything compiles."""
  record = {"robot": "LocomotionEnv", "asset": asset_digest("hopper"),
            "env": env_identity(HOPPER_03), "td3": RUN_CFG.to_dict(), "seeds": [0],
            "env_kwargs": {}, "eval_kwargs": {}, "conditions": [{}], "curriculum": {},
            "representation": None}
  write_record(str(tmp_path), record, resumed=False)
  other = envdesign_jax.make("hopper", kappa=0.5, episode_length=50)
  with pytest.raises(ValueError, match=r"differs in \['env'\].*params\.kappa folder 0\.3 "
                                       r"vs this 0\.5"):
    train_run(other, RUN_CFG, seeds=[0], run_dir=str(tmp_path), log=None)

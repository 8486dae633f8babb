"""The train command line: it trains the runner's program (shared compile), --representation
and --curriculum reach the program and the record, clashes and bad seeds exit with 2; every
TD3Config field with a flag is on the command line."""
from __future__ import annotations

import dataclasses
import json
import os
import re
import types

import jax
import numpy as np
import pandas as pd
import pytest

from envdesign_jax import run
from envdesign_jax.cli import train as cli
from envdesign_jax.run.programs import pretrained_representation
from envdesign_jax.td3 import TD3Config
from tests.helpers.runs import CLI_ARGS, POINT_MASS
from tests.helpers.toy_envs import make_toy


def test_cli_trains_and_the_run_evaluates(tmp_path, capsys):
  run_dir = str(tmp_path / "cli")
  argv = CLI_ARGS + ["--seeds", "2", "--condition", "action_scale=1.0", "--condition",
                     "action_scale=0.5", "--segment-evals", "1", "--run-dir", run_dir]
  assert cli.main(argv, env=POINT_MASS) == 0
  out = capsys.readouterr().out
  assert "final test return" in out
  # a line says that the compile is under way before it starts (issue 12)
  assert -1 < out.find("compiling the training program") < out.find("training program compiled")
  df = run.evaluate_run(run_dir, n_episodes=3, env=POINT_MASS, action_scale=0.25)
  assert len(df) == 4 and set(df.seed) == {0, 1}
  assert np.all(np.isfinite(df.test_return)) and np.all(df.test_length == 50)


def test_representation_from_a_run_folder(tmp_path, capsys):
  """--representation RUN_DIR:SEED trains a new agent on the frozen actor of a trained run (with
  hidden sizes of its own); the run records the source pinned to its checkpoint; a bad seed,
  another robot and another observation size are refused in one line."""
  base = ["--steps", "400", "--start-steps", "100", "--eval-every", "200", "--eval-episodes",
          "2", "--hidden", "8", "--jax-cache", ""]
  src = str(tmp_path / "src")
  assert cli.main(base + ["--seeds", "2", "--run-dir", src, "--no-checkpoint-buffer"],
                  env=POINT_MASS) == 0
  new = str(tmp_path / "new")
  assert cli.main(base + ["--seeds", "1", "--run-dir", new, "--no-checkpoint",
                          "--representation", f"{src}:1"], env=POINT_MASS) == 0
  with open(f"{new}/config.json") as f:
    record = json.load(f)
  assert record["representation"] == f"{os.path.abspath(src)}:1@2"
  # the new agent's actor reads the 8 frozen features, not the 2-d observation
  _, prog = run.get_program(POINT_MASS, None, TD3Config.from_dict(record["td3"]),
                            representation=record["representation"])
  assert prog.td3.nets.init(jax.random.PRNGKey(0))[0]["params"]["Dense_0"]["kernel"].shape[0] == 8
  assert cli.main(base + ["--seeds", "1", "--run-dir", str(tmp_path / "bad"),
                          "--representation", f"{src}:5"], env=POINT_MASS) == 2
  capsys.readouterr()
  assert cli.main(base + ["--seeds", "1", "--run-dir", str(tmp_path / "other"),
                          "--representation", src], env=make_toy("chain")) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and "that run trained PointMass, this run trains DiscountedChain" in err[0]
  assert not (tmp_path / "other").exists()
  with pytest.raises(ValueError, match=r"reads 2-d observations .*this run's are 3-d"):
    pretrained_representation(record["representation"], POINT_MASS, label="PointMass",
                              for_env=types.SimpleNamespace(observation_size=3))
  assert cli.main(base + ["--seeds", "1", "--run-dir", str(tmp_path / "wide"), "--no-checkpoint",
                          "--hidden", "16,16", "--representation", src], env=POINT_MASS) == 0


def test_curriculum_from_the_command_line(tmp_path):
  """--curriculum reaches the training program (train_return follows the schedule) and is
  recorded; a factor both scheduled and set by a condition is refused."""
  env = make_toy("constant")
  base = ["--steps", "800", "--start-steps", "200", "--eval-every", "400", "--eval-episodes",
          "1", "--hidden", "8", "--batch-size", "8", "--seeds", "1", "--no-checkpoint",
          "--jax-cache", ""]
  run_dir = str(tmp_path / "cur")
  assert cli.main(base + ["--curriculum", "reward=step:1:3:400", "--run-dir", run_dir],
                  env=env) == 0
  df = pd.read_csv(f"{run_dir}/curves.csv")
  np.testing.assert_allclose(df.train_return.to_numpy()[1:], [1.0, 3.0], atol=1e-6)
  with open(f"{run_dir}/config.json") as f:
    assert json.load(f)["curriculum"] == {"reward": "step:1.0:3.0:400.0"}
  assert cli.main(base + ["--curriculum", "reward=step:1:3:400", "--condition", "reward=2",
                          "--run-dir", str(tmp_path / "clash")], env=env) == 2


def test_agent_flags_come_from_the_config():
  """Every TD3Config field with a flag is an option with the field's default (preset fields:
  None, the preset decides), and --lr is there too."""
  actions = {a.dest: a for a in cli.build_parser()._actions}
  for f in dataclasses.fields(TD3Config):
    if f.metadata["flag"] is None:
      assert f.name not in actions
      continue
    assert f.name in actions, f.name
    assert actions[f.name].default == (None if f.metadata["preset"] else f.default), f.name
  assert "lr" in actions
  a = cli.build_parser().parse_args(["--hidden", "32,32", "--steps", "4000",
                                     "--no-infinite-bootstrap"])
  assert (a.hidden_sizes, a.total_steps, a.infinite_bootstrap) == ("32,32", 4000, False)


@pytest.mark.parametrize("argv, match", [
    (["--condition", "kappa=abc"], "--condition 'kappa=abc': kappa must be a number in \\[0, 1\\]"),
    (["--condition", "discount=5"], "--condition 'discount=5': discount must be a number in"),
    (["--condition", "actor_lr=nan"], "actor_lr must be a finite number >= 0"),
    (["--condition", "expl_noise=-1"], "expl_noise must be a finite number >= 0"),
    (["--condition", "kappa=0.1,kappa=0.2"], "--condition: kappa given twice"),
    (["--condition", "kappa=0.1", "--condition", "kappa=0.1"], "given twice"),
    (["--kappa", "0.5", "--condition", "kappa=0.2"], "sets kappa, which --kappa 0.5 sets too"),
    (["--expl-noise", "0.3", "--condition", "expl_noise=0.1"], "--expl-noise 0.3 sets too"),
    (["--condition", "kappa"], "expected KEY=VALUE"),
    (["--hidden", "abc"], "--hidden takes comma-separated layer sizes .* got 'abc'"),
    (["--curriculum", "kappa=step:5:0:100"], "--curriculum: curriculum kappa: start value"),
])
def test_bad_options_are_one_line_naming_the_option(argv, match, capsys, tmp_path):
  with pytest.raises(SystemExit) as e:
    cli.main(argv + ["--run-dir", str(tmp_path / "never"), "--jax-cache", ""])
  assert e.value.code == 2
  err = capsys.readouterr().err.strip().splitlines()[-1]
  assert re.search(match, err), err
  assert not (tmp_path / "never").exists()


def test_run_dir_problems_and_ctrl_c_are_one_line(tmp_path, capsys, monkeypatch):
  afile = tmp_path / "a_file"
  afile.write_text("x")
  assert cli.main(CLI_ARGS + ["--run-dir", str(afile / "sub")], env=POINT_MASS) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and err[0].startswith(f"error: run folder {afile / 'sub'}"), err

  def interrupted(*args, **kwargs):
    raise KeyboardInterrupt
  monkeypatch.setattr(cli, "train_run", interrupted)
  assert cli.main(CLI_ARGS + ["--run-dir", str(tmp_path / "r")], env=POINT_MASS) == 130
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and err[0].startswith("interrupted:") and "resume" in err[0], err


def test_the_evaluate_command_says_a_bad_folder_or_factor_in_one_line(tmp_path, capsys):
  from envdesign_jax.cli import evaluate as cli_evaluate
  assert cli_evaluate.main([str(tmp_path / "nowhere"), "--episodes", "1"]) == 2
  err = capsys.readouterr().err
  assert err.startswith("error: ") and "is not a run folder" in err and "Traceback" not in err

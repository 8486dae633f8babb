"""What a run folder gains beside curves.csv: every test episode (episodes.csv), the summary table
(against stats on the same frame and a hand computation), the bootstrap-band plot, the
progress_fn hook, TensorBoard series per (condition, seed), the ETA, and the policy export
(load_policy's actions equal the final state's actor; evaluate_run through the export equals
evaluate_run through the checkpoint)."""
from __future__ import annotations

import functools
import glob
import json
import os
import shutil
import struct

import jax
import numpy as np
import pandas as pd
import pytest

from envdesign_jax import policy, run, stats
from envdesign_jax.run import curves, progress, summary
from envdesign_jax.td3 import run_episodes
from tests.helpers.runs import POINT_MASS, RUN_CFG, RUN_KW

N_EVALS = RUN_CFG.total_steps // RUN_CFG.eval_every + 1


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
  run_dir = str(tmp_path_factory.mktemp("outputs") / "run")
  seen, lines = [], []
  result = run.train_run(POINT_MASS, RUN_CFG, run_dir=run_dir,
                         **{**RUN_KW, "log": lines.append,
                            "progress_fn": lambda s, m: seen.append((s, m))})
  return run_dir, result, seen, lines


def test_episodes_csv_holds_every_test_episode(trained):
  run_dir, result, _, _ = trained
  ep = pd.read_csv(os.path.join(run_dir, "episodes.csv"))
  assert len(ep) == 2 * 2 * N_EVALS * RUN_CFG.eval_episodes
  assert sorted(set(ep.episode)) == list(range(RUN_CFG.eval_episodes))
  cur = pd.read_csv(os.path.join(run_dir, "curves.csv"))
  key = ["condition", "seed", "env_steps"]
  mean = ep.groupby(key)["return"].mean().rename("ep_mean")
  std = ep.groupby(key)["return"].std(ddof=0).rename("ep_std")
  both = cur.join(mean, on=key).join(std, on=key)
  np.testing.assert_allclose(both.ep_mean, both.test_return, rtol=1e-5, atol=1e-4)
  np.testing.assert_allclose(both.ep_std, both.test_return_std, rtol=1e-4, atol=1e-4)
  assert "episode_returns" not in result.curves.columns


def test_summary_table_is_stats_of_the_curves(trained):
  run_dir, _, _, _ = trained
  cur = pd.read_csv(os.path.join(run_dir, "curves.csv"))
  tab = pd.read_csv(os.path.join(run_dir, "summary.csv")).set_index("condition")
  # by hand for one condition: each seed's last three evaluations, then the mean over seeds
  for cond, g in cur.groupby("condition"):
    finals = [s.sort_values("env_steps").test_return.to_numpy()[-3:].mean()
              for _, s in g.groupby("seed")]
    assert tab.loc[cond, "final"] == pytest.approx(np.mean(finals))
    assert tab.loc[cond, "n_seeds"] == 2
    # two seeds: the percentile bootstrap's 95 % ends are the two seeds' own values
    assert (tab.loc[cond, "final_lo"], tab.loc[cond, "final_hi"]) == pytest.approx(
        (min(finals), max(finals)))
    assert tab.loc[cond, "iqm_final"] == pytest.approx(np.mean(finals))   # IQM of two = mean
  ref = stats.summary_table(cur).set_index("condition")
  for c in ("auc", "auc_lo", "auc_hi"):
    np.testing.assert_allclose(tab[c], ref.loc[tab.index, c])
  md = open(os.path.join(run_dir, "summary.md")).read()
  assert "| action_scale=0.5 | 2 | 800 |" in md and "95 % percentile-bootstrap" in md


def test_band_plot_and_iqm_table_across_folders(trained, tmp_path):
  run_dir, _, _, _ = trained
  assert os.path.getsize(os.path.join(run_dir, "curves.png")) > 1000
  cur = pd.read_csv(os.path.join(run_dir, "curves.csv"))
  two = pd.concat([cur.assign(robot="a"), cur.assign(robot="b", test_return=cur.test_return + 1)])
  iq = summary.iqm_table(two, task="robot", n_boot=200).set_index("condition")
  assert (iq.n_runs == 2).all() and (iq.n_tasks == 2).all()
  fin = stats.per_seed_scores(two, by=("condition", "robot"))
  for cond, g in fin.groupby("condition"):
    assert iq.loc[cond, "iqm"] == pytest.approx(stats.iqm(g["final"].to_numpy()))
  one = cur[cur.condition == cur.condition.iloc[0]]           # one condition: no IQM panel
  curves.plot_curves(one, str(tmp_path / "c.png"))
  assert os.path.getsize(tmp_path / "c.png") > 1000
  assert summary.main([run_dir, run_dir]) == 0


def test_progress_fn_gets_every_evaluation(trained):
  _, result, seen, lines = trained
  assert [s for s, _ in seen] == list(range(0, RUN_CFG.total_steps + 1, RUN_CFG.eval_every))
  for s, m in seen:
    assert m["test_return"].shape == (2, 2) and m["episode_returns"].shape == (2, 2, 2)
    rows = result.curves[result.curves.env_steps == s]
    for i, (_, g) in enumerate(rows.groupby("condition", sort=False)):
      np.testing.assert_array_equal(m["test_return"][i], g.sort_values("seed").test_return)
  assert all("ETA" in x for x in lines if "env steps" in x and "agent steps/s" in x)
  assert "ETA 0s" in [x for x in lines if "agent steps/s" in x][-1]


def test_eta_and_format():
  assert progress.eta_seconds(10.0, 2, 3) == 15.0
  assert progress.eta_seconds(10.0, 0, 3) == float("inf")
  assert progress.eta_seconds(10.0, 2, 0) == 0.0
  assert [progress.format_eta(s) for s in (42, 185, 3725, float("inf"))] == [
      "42s", "3m05s", "1h02m", "?"]


def _events(path):
  """(tag, step, value) of a TFRecord event file, read with tensorboardX's protobuf classes."""
  from tensorboardX.proto import event_pb2
  out = []
  with open(path, "rb") as f:
    while head := f.read(12):
      (n,) = struct.unpack("<Q", head[:8])
      ev = event_pb2.Event.FromString(f.read(n))
      f.read(4)
      out += [(v.tag, ev.step, v.simple_value) for v in ev.summary.value]
  return out


def test_tensorboard_series_per_condition_and_seed(trained, tmp_path):
  _, result, seen, _ = trained
  tb = progress.TensorBoardProgress(str(tmp_path / "tb"), RUN_KW["conditions"], RUN_KW["seeds"])
  for s, m in seen:
    tb(s, m)
  tb.close()
  files = sorted(glob.glob(str(tmp_path / "tb" / "*" / "*" / "events.*")))
  assert len(files) == 4
  ev = _events(glob.glob(str(tmp_path / "tb" / "action_scale=0.5" / "seed1" / "events.*"))[0])
  got = [(step, v) for tag, step, v in ev if tag == "test_return"]
  want = result.curves.query("condition == 'action_scale=0.5' and seed == 1")
  assert [s for s, _ in got] == list(want.env_steps)
  np.testing.assert_allclose([v for _, v in got], want.test_return, rtol=1e-6)
  # losses are NaN before the first update: those points are skipped
  assert len([1 for tag, _, _ in ev if tag == "critic_loss"]) == np.isfinite(
      want.critic_loss).sum()


def test_exported_policy_acts_like_the_trained_actor(trained):
  run_dir, result, _, _ = trained
  with open(os.path.join(run_dir, "policy", "policy.json")) as f:
    info = json.load(f)
  assert info["observation_layout"] == ["obs[0]", "obs[1]"]
  assert [c["eval_factors"]["action_scale"] for c in info["conditions"]] == [1.0, 0.5]
  act, info = policy.load_policy(run_dir, condition="action_scale=0.5", seed=1)
  assert info["env_steps"] == RUN_CFG.total_steps and info["seed"] == 1
  _, prog = run.get_program(POINT_MASS, None, RUN_CFG)
  actor = jax.tree.map(lambda x: x[1, 1], result.state.agent.actor)
  obs = np.random.default_rng(0).normal(size=(7, 2)).astype(np.float32)
  np.testing.assert_array_equal(np.asarray(act(obs)), np.asarray(prog.td3.nets.actor(actor, obs)))
  with pytest.raises(ValueError, match="seed 5"):
    policy.load_policy(run_dir, seed=5)
  with pytest.raises(ValueError, match="no exported policy"):
    policy.load_policy(os.path.dirname(run_dir))


def test_evaluate_through_the_export_equals_the_checkpoint(trained):
  run_dir, _, _, _ = trained
  a = run.evaluate_run(run_dir, n_episodes=3, env=POINT_MASS, action_scale=0.25)
  b = run.evaluate_run(run_dir, n_episodes=3, env=POINT_MASS, action_scale=0.25,
                       step=RUN_CFG.total_steps // RUN_CFG.eval_every)
  pd.testing.assert_frame_equal(a, b)
  ep = run.evaluate_run(run_dir, n_episodes=3, env=POINT_MASS, per_episode=True)
  assert len(ep) == 2 * 2 * 3 and set(ep.columns) >= {"episode", "return", "length"}


def test_each_seed_is_tested_from_starts_of_its_own(trained):
  """evaluate_run's episodes of (condition, seed) are those of that one policy run alone by
  run_episodes from key fold_in(PRNGKey(12345), seed): the seeds do not share one draw."""
  run_dir, result, _, _ = trained
  ep = run.evaluate_run(run_dir, n_episodes=3, env=POINT_MASS, per_episode=True)
  _, prog = run.get_program(POINT_MASS, None, RUN_CFG)
  with open(os.path.join(run_dir, "config.json")) as f:
    record = json.load(f)
  _, eval_params, _ = run.condition_params(POINT_MASS, RUN_CFG, record["eval_kwargs"],
                                           record["conditions"])
  firsts = []
  for c, s in [(1, 1), (0, 1), (1, 0)]:
    actor = jax.tree.map(lambda x, c=c, s=s: x[c, s], result.state.agent.actor)
    key = jax.random.fold_in(jax.random.PRNGKey(12345), RUN_KW["seeds"][s])
    ret, length = run_episodes(POINT_MASS, jax.tree.map(lambda x, c=c: x[c], eval_params),
                               functools.partial(prog.td3.nets.actor, actor), key, 3,
                               prog.td3.eval_max_steps)
    mine = ep[(ep.condition == run.condition_label(record["conditions"][c]))
              & (ep.seed == RUN_KW["seeds"][s])].sort_values("episode")
    np.testing.assert_allclose(mine["return"], np.asarray(ret), rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(mine["length"], np.asarray(length))
    firsts.append(POINT_MASS.reset_state(jax.tree.map(lambda x, c=c: x[c], eval_params),
                                         jax.random.split(key, 3)[0]).obs)
  assert not np.allclose(firsts[0], firsts[2])     # seeds 1 and 0 start elsewhere


def test_a_stale_export_is_skipped_for_the_latest_checkpoint(trained, tmp_path, capsys):
  """policy/ from an earlier call than the latest checkpoint (a later call interrupted or
  diverged): evaluate_run uses the checkpoint, with a note, not the old export."""
  run_dir = str(tmp_path / "run")
  shutil.copytree(trained[0], run_dir)
  pol = os.path.join(run_dir, "policy")
  with np.load(os.path.join(pol, "actor.npz")) as z:
    zeros = {k: np.zeros_like(z[k]) for k in z.files}    # an actor unlike the checkpoint's
  np.savez(os.path.join(pol, "actor.npz"), **zeros)
  with open(os.path.join(pol, "policy.json")) as f:
    info = json.load(f)
  n = RUN_CFG.total_steps // RUN_CFG.eval_every
  latest = run.evaluate_run(run_dir, n_episodes=2, env=POINT_MASS, step=n)
  # the export claims the latest env steps: it is used (so the zeroed actor shows)
  assert not run.evaluate_run(run_dir, n_episodes=2, env=POINT_MASS).equals(latest)
  capsys.readouterr()
  with open(os.path.join(pol, "policy.json"), "w") as f:
    json.dump({**info, "env_steps": RUN_CFG.eval_every}, f)
  pd.testing.assert_frame_equal(run.evaluate_run(run_dir, n_episodes=2, env=POINT_MASS), latest)
  out = capsys.readouterr().out
  assert f"policy/ is from env step {RUN_CFG.eval_every}" in out and "latest checkpoint" in out


def test_summary_refuses_folders_of_different_robots(trained, tmp_path, capsys):
  """The IQM over folders pools raw returns: folders of two robots are refused, one line."""
  run_dir = trained[0]
  other = tmp_path / "other"
  other.mkdir()
  cur = pd.read_csv(os.path.join(run_dir, "curves.csv"))
  cur.assign(robot="hopper").to_csv(other / "curves.csv", index=False)
  with pytest.raises(SystemExit) as e:
    summary.main([run_dir, str(other)])
  assert e.value.code == 2
  err = capsys.readouterr().err.strip().splitlines()[-1]
  assert "different robots" in err and "hopper" in err and cur.robot.iloc[0] in err
  assert not (other / "summary.md").exists()                 # refused before writing anything
  assert summary.main([str(other)]) == 0                      # one folder alone: fine


def test_diverged_seeds_are_listed_and_left_out_of_the_intervals(tmp_path):
  """A hand-made curves frame: seed 2 of "a" diverges at its last evaluation, both seeds of "c"
  diverge; the table names them and scores only the seeds that did not diverge."""
  steps = [0, 100, 200, 300]
  rows = []
  for cond, seeds in (("a", (0, 1, 2)), ("b", (0, 1)), ("c", (0, 1))):
    for s in seeds:
      for k, t in enumerate(steps):
        v = 10.0 * s + k + (100 if cond == "b" else 0)
        if (cond, s) == ("a", 2) and t == 300 or cond == "c" and t >= 200:
          v = np.nan
        rows.append({"robot": "toy", "condition": cond, "seed": s, "env_steps": t,
                     "test_return": v})
  df = pd.DataFrame(rows)
  tab = summary.run_summary(df, n_boot=200).set_index("condition")
  assert list(tab.index) == ["a", "b", "c"]
  assert tab.diverged_seeds.to_dict() == {"a": "2", "b": "", "c": "0 1"}
  assert tab.n_seeds.to_dict() == {"a": 2, "b": 2, "c": 0}
  # a: seeds 0 and 1 only, each's last three evaluations 1, 2, 3 (+10 s): finals 2 and 12
  assert tab.loc["a", "final"] == pytest.approx(7.0)
  assert (tab.loc["a", "final_lo"], tab.loc["a", "final_hi"]) == pytest.approx((2.0, 12.0))
  assert tab.loc["a", "auc"] == pytest.approx(np.mean([1.5, 11.5]))
  assert tab.loc["b", "final"] == pytest.approx(107.0)
  assert np.isnan(tab.loc["c", "final"]) and np.isnan(tab.loc["c", "iqm_final"])
  assert tab.loc["a", "env_steps"] == 300 and tab.loc["c", "env_steps"] == 100
  md = summary.summary_markdown(tab.reset_index(), "t")
  assert "| a | 2 | 300 |" in md and md.splitlines()[-3].endswith("| 2 |")
  assert md.splitlines()[-2].endswith("| - |") and md.splitlines()[-1].endswith("| 0 1 |")
  curves.plot_curves(df, str(tmp_path / "c.png"))            # draws, "c" without an IQM point
  assert os.path.getsize(tmp_path / "c.png") > 1000

"""The study's numbers: findings (each condition against the reference, paired by seed), their
sentences in STUDY.md, the table and the ISD generalisation table, against hand computations on
hand-made curves."""
from __future__ import annotations

import json
import os
import types

import numpy as np
import pandas as pd
import pytest

from envdesign_jax.run import condition_label
from envdesign_jax.study import SECTIONS, report, runner
from envdesign_jax.study.generalisation import (
  CrossTest,
  at_reference,
  generalisation_lines,
  generalisation_markdown,
  matching_vs_reference,
)
from envdesign_jax.study.train import Settings
from envdesign_jax.td3 import TD3Config

STEPS = [0, 100, 200, 300, 400]


def _curves(values: dict) -> pd.DataFrame:
  """values: {(condition, seed): [test return at each of STEPS]}; one robot, all finished."""
  rows = [{"robot": "hopper", "condition": c, "seed": s, "env_steps": t, "test_return": float(v),
           "finished": True}
          for (c, s), vs in values.items() for t, v in zip(STEPS, vs, strict=True)]
  return pd.DataFrame(rows)


def test_findings_are_the_paired_differences_by_hand():
  # reference: seed s returns 10 s at every evaluation; "better": the reference + 5, 15, 25,
  # 35, 45 at the five evaluations, the same gap for every seed
  ref = {("base", s): [10.0 * s] * 5 for s in range(3)}
  better = {("better", s): [10.0 * s + d for d in (5, 15, 25, 35, 45)] for s in range(3)}
  df = _curves({**ref, **better})
  (f,) = report.findings(df, "base", "sec")
  final_gap = np.mean([25.0, 35.0, 45.0])                 # the last three evaluations' gaps
  # AUC gap: trapezoid of (5, 15, 25, 35, 45) over 0..400 / 400 = 25
  assert f["final"] == pytest.approx(final_gap) and f["auc"] == pytest.approx(25.0)
  assert (f["final_lo"], f["final_hi"]) == pytest.approx((final_gap, final_gap))
  assert f["n_seeds"] == 3 and f["env_steps"] == 400
  line = report.finding_line(f)
  assert "**better** vs base: ends higher (+35.0, 95% CI +35.0 to +35.0)" in line
  assert "learns faster (+25.0" in line and "3 seeds, 400 env steps" in line


def test_a_gap_within_the_noise_is_called_no_difference():
  ref = {("base", s): [0.0] * 5 for s in range(4)}
  other = {("other", s): [v] * 5 for s, v in enumerate([-2.0, 3.0, -1.0, 2.0])}
  (f,) = report.findings(_curves({**ref, **other}), "base", "sec")
  assert f["final"] == pytest.approx(0.5)                 # (-2 + 3 - 1 + 2) / 4
  assert f["final_lo"] < 0 < f["final_hi"] and -2 <= f["final_lo"] and f["final_hi"] <= 3
  assert "ends no differently (+0.5" in report.finding_line(f)


def test_unfinished_runs_stay_out_of_table_and_findings():
  df = _curves({("base", 0): [1, 2, 3, 4, 5], ("other", 0): [1, 1, 1, 1, 1]})
  df.loc[df.condition == "other", "finished"] = False
  assert report.findings(df, "base", "sec") == []
  t = report.table(df)
  assert list(t.condition) == ["base"] and t.final.iloc[0] == pytest.approx(4.0)
  assert t.auc.iloc[0] == pytest.approx(3.0)               # trapezoid of 1..5 over 0..400 / 400
  assert "| hopper | base | 1 | 4.0 [4.0, 4.0] | 3.0 [3.0, 3.0] |" in report.table_markdown(t)


def test_the_figure_says_where_a_cut_condition_stops(tmp_path):
  """A condition whose runs are not all finished (a cut run, shown to where it got) is
  labelled "cut at N" in the figure's legend; finished ones are not."""
  df = _curves({("base", s): [1, 2, 3, 4, 5] for s in range(2)})
  part = _curves({("cut", s): [1, 1, 1] + [0, 0] for s in range(2)})
  part = part[part.env_steps <= 200].assign(finished=False)
  labels = report.figure(pd.concat([df, part]), str(tmp_path / "f.png"), "t")
  assert labels == ["base (2 seeds)", "cut (2 seeds, cut at 200)"]
  assert os.path.getsize(tmp_path / "f.png") > 0


def test_study_md_is_made_of_the_sections_findings(tmp_path):
  df = _curves({**{("base", s): [0.0] * 5 for s in range(3)},
                **{("up", s): [10.0] * 5 for s in range(3)}})
  fs = report.findings(df, "base", "isd")
  (tmp_path / "isd").mkdir()
  (tmp_path / "isd" / "findings.json").write_text(json.dumps({
      "title": "Initial-state distribution", "seeds": [0, 1, 2], "budget": 400, "commit": "abc",
      "command": "cmd hopper", "commands": ["cmd walker2d", "cmd hopper"],
      "lines": [report.finding_line(f) for f in fs],
      "missing": ["walker2d kappa=1: not started"]}))
  report.write_study(str(tmp_path))
  text = (tmp_path / "STUDY.md").read_text()
  assert "## Initial-state distribution (`isd`)" in text and "3 seeds x 400 env steps" in text
  # every process that trained the section is named, not only the last one
  assert "commit abc; `cmd walker2d`, then `cmd hopper`" in text
  assert "- hopper: **up** vs base: ends higher (+10.0, 95% CI +10.0 to +10.0)" in text
  assert "- missing: walker2d kappa=1: not started" in text


def test_generalisation_pairs_matching_and_narrow_policies_by_seed():
  rows = []
  for seed in (0, 1):
    for train in (0.0, 0.5):
      for test in (0.0, 0.5):
        ret = 100 * train + 10 * test + seed          # a made-up but known return
        rows.append({"robot": "hopper", "seed": seed, "train_value": train, "test_value": test,
                     "test_return": ret})
  df = pd.DataFrame(rows)
  pairs = matching_vs_reference(df)
  at = pairs[pairs.value == 0.5]
  assert list(at.policy) == [55.0, 56.0] and list(at.reference) == [5.0, 6.0]
  md = generalisation_markdown(df)
  assert "| 0.5 | 55.5 [55.0, 56.0] | 5.5 [5.0, 6.0] | 50.0 [50.0, 50.0] |" in md
  assert "| 0.5 | 50.5 | 55.5 |" in md                    # trained 0.5, tested 0 and 0.5
  (line,) = generalisation_lines(df, min_seeds=2)
  assert line == ("hopper: tested at kappa = 0.5, trained at it vs trained at kappa = 0: the "
                  "matching policy scores higher (+50.0, 95% CI +50.0 to +50.0); 2 seeds")


def test_torque_cross_test_compares_each_lambda_policy_on_the_original_robot():
  """The torque section's cross-test: each lambda policy tested at lambda = 1 against the
  lambda = 1 policy, paired by seed (hand-made returns: 100 train + 10 test + seed, so at
  lambda = 1 the lambda = 1.6 policy is ahead by 60 and the lambda = 0.6 one behind by 40)."""
  rows = [{"robot": "hopper", "seed": seed, "train_value": tr, "test_value": te,
           "test_return": 100 * tr + 10 * te + seed}
          for seed in range(3) for tr in (0.6, 1.0, 1.6) for te in (0.6, 1.0, 1.6)]
  df = pd.DataFrame(rows)
  pairs = at_reference(df, 1.0)
  hi = pairs[pairs.value == 1.6]
  assert list(hi.policy) == [170.0, 171.0, 172.0] and list(hi.reference) == [110.0, 111.0, 112.0]
  cross = CrossTest("torque_scale", "lambda", 1.0, "lambda = 1", lines=("at_reference",))
  low, high = generalisation_lines(df, cross)
  assert low == ("hopper: tested at lambda = 1, trained at lambda = 0.6 vs trained at lambda = 1: "
                 "the lambda = 1 policy scores higher (-40.0, 95% CI -40.0 to -40.0); 3 seeds")
  assert high.startswith("hopper: tested at lambda = 1, trained at lambda = 1.6 vs trained at "
                         "lambda = 1: the lambda = 1.6 policy scores higher (+60.0")
  md = generalisation_markdown(df, cross)
  assert "| 1.6 | 171.0 [170.0, 172.0] | 111.0 [110.0, 112.0] | 60.0 [60.0, 60.0] |" in md
  assert "| 0.6 | 67.0 | 71.0 | 77.0 |" in md           # trained 0.6 on every test lambda
  with pytest.raises(ValueError, match=r"'both'.*allowed: \['matching', 'at_reference'\]"):
    CrossTest("torque_scale", "lambda", 1.0, "lambda = 1", lines=("both",))


def test_a_cross_test_without_the_reference_policy_says_so_instead_of_empty_tables():
  """Only the lambda = 1.6 policies were tested (the lambda = 1 run kept no checkpoints): the
  paired tables have nothing to pair, so they are replaced by a sentence; the all-pairs table
  and the other robot's paired tables stay."""
  rows = [{"robot": robot, "seed": seed, "train_value": tr, "test_value": te,
           "test_return": 100 * tr + 10 * te + seed}
          for robot, trains in (("walker2d", (1.6,)), ("hopper", (1.0, 1.6)))
          for seed in range(3) for tr in trains for te in (0.6, 1.0, 1.6)]
  cross = CrossTest("torque_scale", "lambda", 1.0, "lambda = 1", lines=("at_reference",))
  md = generalisation_markdown(pd.DataFrame(rows), cross)
  walker, hopper = md.split("### walker2d")[1].split("### hopper")
  assert "No policy trained at lambda = 1 was tested here (only lambda = 1.6)" in walker
  assert "| test lambda |" not in walker and "| trained lambda |" not in walker
  assert "| 1.6 | 167.0 | 171.0 | 177.0 |" in walker      # 160 + 10 test + mean seed 1
  assert "No policy" not in hopper
  assert "| 1.6 | 171.0 [170.0, 172.0] | 111.0 [110.0, 112.0] | 60.0 [60.0, 60.0] |" in hopper


def test_two_seeds_give_a_gap_but_no_direction():
  df = _curves({**{("base", s): [0.0] * 5 for s in range(2)},
                **{("up", s): [10.0 + s] * 5 for s in range(2)}})
  (f,) = report.findings(df, "base", "sec")
  line = report.finding_line(f)
  assert f["final"] == pytest.approx(10.5)
  assert "final test return +10.5, area under the curve +10.5 (too few seeds" in line


def test_generalisation_cache_is_keyed_by_run_folder_and_keeps_other_robots(tmp_path, monkeypatch):
  """A second study in the same --out with another budget (another run folder) is tested
  afresh, not served the first one's rows; a call on another robot keeps hopper's rows."""
  sec = SECTIONS["isd"]
  s = Settings(config=TD3Config(), seeds=(0, 1), out=str(tmp_path), log=None)
  where = {}                       # robot -> the run folder's basename locate() "finds"
  calls = []
  monkeypatch.setattr(runner, "locate", lambda job, out, config, seeds: types.SimpleNamespace(
      path=str(tmp_path / "runs" / job.robot / where[job.robot]), finished=True))

  def cross_test(folder, jobs, factor, values, n_episodes):
    calls.append(os.path.basename(folder.path))
    mark = float(len(calls))      # every test of a folder gives its own made-up return
    return pd.DataFrame([{"condition": condition_label(dict(j.traced)), "seed": seed,
                          "test_value": v, "test_return": mark}
                         for v in values for j in jobs for seed in s.seeds])

  monkeypatch.setattr(runner.stages, "cross_test", cross_test)

  def gen(robot, folder):
    where[robot] = folder
    rows, notes = runner._generalisation(sec, runner._plan([sec], [robot], s), s)
    assert notes == [f"{robot}: each seed's policies are tested from 10 initial states of "
                     "their own (key 12345 folded with the seed), the same for every condition "
                     "and test value"]
    return rows

  n_hopper = 8 * 8 * 2                            # 8 trained kappas x 8 test kappas x 2 seeds
  first = gen("hopper", "budget300k")
  assert calls == ["budget300k"] and len(first) == n_hopper and set(first.test_return) == {1.0}
  again = gen("hopper", "budget300k")            # cached: nothing is tested again
  assert calls == ["budget300k"] and set(again.test_return) == {1.0}
  other = gen("hopper", "budget1M")              # the same conditions and row count, new folder
  assert calls == ["budget300k", "budget1M"] and set(other.test_return) == {2.0}
  walker = gen("walker2d", "w")
  assert len(walker) == n_hopper and set(walker.robot) == {"walker2d"}
  csv = pd.read_csv(tmp_path / "isd" / "generalisation.csv")
  assert csv.groupby("robot").size().to_dict() == {"hopper": n_hopper, "walker2d": n_hopper}
  assert set(csv[csv.robot == "hopper"].folder) == {"budget1M"}
  assert set(csv[csv.robot == "hopper"].test_return) == {2.0}

  def unreadable(folder, jobs, factor, values, n_episodes):
    raise ValueError("no checkpoints in it")
  monkeypatch.setattr(runner.stages, "cross_test", unreadable)
  where["hopper"] = "copied"                      # a finished folder without its policies
  rows, skipped = runner._generalisation(sec, runner._plan([sec], ["hopper"], s), s)
  assert rows is None and len(skipped) == 1
  assert skipped[0].startswith("hopper kappa=0, kappa=0.2,") and skipped[0].endswith(
    "(runs/hopper/copied): not tested, no checkpoints in it")
  assert set(pd.read_csv(tmp_path / "isd" / "generalisation.csv").folder) == {"budget1M", "w"}


def test_rows_of_the_earlier_shared_draw_are_tested_again_or_kept_for_the_whole_robot(
    tmp_path, monkeypatch):
  """A cache written before rows named their draw (one key for every seed): a robot whose
  folders all have checkpoints is tested again with per-seed starts; a robot with a folder
  that cannot be (no checkpoints) keeps the earlier rows for every folder, so its comparisons
  stay paired, and the README line says why; a folder of such a robot with no cached rows at
  all is tested with the new draw, and the line names it as not paired."""
  sec = SECTIONS["isd"]
  s = Settings(config=TD3Config(), seeds=(0, 1), out=str(tmp_path), log=None)
  folders = {"hopper": ["k0", "k_rest"], "walker2d": ["w0", "w_rest"],
             "halfcheetah": ["c0", "c1"]}
  monkeypatch.setattr(runner, "locate", lambda job, out, config, seeds: types.SimpleNamespace(
      path=str(tmp_path / "runs" / job.robot / folders[job.robot][job.traced != ()]),
      finished=True))
  for robot, names in folders.items():
    for name in names:
      os.makedirs(tmp_path / "runs" / robot / name / "checkpoints" / "1")
  for robot, name in (("hopper", "k_rest"), ("halfcheetah", "c1")):      # copied: empty
    os.rmdir(tmp_path / "runs" / robot / name / "checkpoints" / "1")
  kappas = {"hopper": [0, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 1], "halfcheetah": [0, 1]}
  kappas["walker2d"] = kappas["hopper"]
  earlier = pd.DataFrame([{"robot": r, "folder": folders[r][k != 0], "condition": f"kappa={k:g}",
                           "seed": seed, "test_value": t, "train_value": k, "test_return": -1.0}
                          for r in folders for k in kappas[r] for t in kappas[r]
                          for seed in s.seeds if (r, k) != ("halfcheetah", 0)])
  os.makedirs(tmp_path / "isd")
  earlier.to_csv(tmp_path / "isd" / "generalisation.csv", index=False)
  calls = []

  def cross_test(folder, jobs, factor, values, n_episodes):
    calls.append(os.path.basename(folder.path))
    return pd.DataFrame([{"condition": condition_label(dict(j.traced)), "seed": seed,
                          "test_value": v, "test_return": 5.0}
                         for v in values for j in jobs for seed in s.seeds])
  monkeypatch.setattr(runner.stages, "cross_test", cross_test)
  for robot in folders:
    rows, notes = runner._generalisation(sec, runner._plan([sec], [robot], s), s)
    assert len(rows) == len(kappas[robot]) ** 2 * 2
    if robot == "halfcheetah":   # c1 is kept; c0 had no rows, so it is tested with the new draw
      got = rows.groupby(["folder", "draw"]).test_return.unique().map(list).to_dict()
      assert got == {("c0", runner.stages.DRAW): [5.0], ("c1", runner.EARLIER_DRAW): [-1.0]}
      assert notes == ["halfcheetah: the test starts are the earlier draw (key 12345 for every "
                       "seed: the same 10 initial states for every policy), kept because its "
                       "policies cannot be tested again (no checkpoints in runs/halfcheetah/c1); "
                       "runs/halfcheetah/c0 had no rows of that draw and is tested from starts "
                       "of key 12345 folded with the seed, so its comparisons with the rest are "
                       "not paired"]
    elif robot == "hopper":        # k0 could be tested again, but k_rest cannot: both kept
      assert set(rows.test_return) == {-1.0} and set(rows.draw) == {runner.EARLIER_DRAW}
      assert notes == ["hopper: the test starts are the earlier draw (key 12345 for every "
                       "seed: the same 10 initial states for every policy), kept because its "
                       "policies cannot be tested again (no checkpoints in runs/hopper/k_rest)"]
    else:
      assert set(rows.test_return) == {5.0} and set(rows.draw) == {runner.stages.DRAW}
  assert calls == ["w0", "w_rest", "c0"]
  csv = pd.read_csv(tmp_path / "isd" / "generalisation.csv")
  assert csv.groupby(["robot", "draw"]).size().to_dict() == {
      ("hopper", runner.EARLIER_DRAW): 128, ("walker2d", runner.stages.DRAW): 128,
      ("halfcheetah", runner.EARLIER_DRAW): 4, ("halfcheetah", runner.stages.DRAW): 4}
  for robot in ("walker2d", "halfcheetah"):
    runner._generalisation(sec, runner._plan([sec], [robot], s), s)
  assert calls == ["w0", "w_rest", "c0"]         # now cached under the new draw


def test_readme_and_findings_name_the_commit_and_card_that_trained_the_runs(tmp_path):
  """A report written elsewhere (--report-only on a CPU, after a commit) keeps the provenance of
  the runs: their run_info.json records, not the writing process's checkout and devices."""
  def info(folder, records):
    d = tmp_path / folder
    d.mkdir(parents=True)
    (d / "run_info.json").write_text(json.dumps(records))

  h100 = [{"id": 0, "platform": "gpu", "kind": "NVIDIA H100 80GB HBM3", "process": 0}]
  info("runs/hopper/a", [{"git": {"commit": "aaa111", "dirty": False}, "devices": h100},
                         {"git": {"commit": "bbb222", "dirty": True}, "devices": h100}])
  info("runs/hopper/b", [{"git": {"commit": "aaa111", "dirty": False}, "devices": h100}])
  status = [{"robot": "hopper", "condition": c, "status": "finished", "folder": f}
            for c, f in (("base", "runs/hopper/a"), ("up", "runs/hopper/b"),
                         ("other", "runs/hopper/a"))] + [
            {"robot": "hopper", "condition": "late", "status": "not started", "folder": ""}]
  prov = report.provenance(str(tmp_path), status)
  assert prov == {"commits": ["aaa111", "bbb222 (dirty: uncommitted changes)"],
                  "devices": ["gpu:NVIDIA H100 80GB HBM3"]}
  assert report.provenance(str(tmp_path), status[-1:]) == {}      # nothing trained yet
  # a device's copy whose git folder lagged its tree: the call's $ENVDESIGN_COMMIT is named too
  info("runs/hopper/c", [{"git": {"commit": "aaa111", "dirty": True, "given": "ccc333"}}])
  assert report.provenance(str(tmp_path), [{**status[0], "folder": "runs/hopper/c"}]) == {
      "commits": ["aaa111 (dirty: uncommitted changes) (the call's $ENVDESIGN_COMMIT: ccc333)"],
      "devices": []}

  df = _curves({**{("base", s): [0.0] * 5 for s in range(3)},
                **{("up", s): [10.0] * 5 for s in range(3)}})
  sec = types.SimpleNamespace(name="sec", title="A section", about="what it varies",
                              reference="base")
  config = TD3Config(total_steps=400, start_steps=100, eval_every=100)
  s = Settings(config=config, seeds=(0, 1, 2), out=str(tmp_path), log=None)
  report.write_section(sec, df.assign(run_folder="runs/hopper/a"), status[:2], s, "cmd")
  readme = (tmp_path / "sec" / "README.md").read_text()
  assert ("- commit that trained the runs: aaa111, bbb222 (dirty: uncommitted changes)"
          in readme)
  assert "- device(s) that trained them: gpu:NVIDIA H100 80GB HBM3" in readme
  assert f"- this report: commit {report.commit()} on cpu:" in readme
  fj = json.loads((tmp_path / "sec" / "findings.json").read_text())
  assert fj["commit"] == "aaa111, bbb222 (dirty: uncommitted changes)"
  report.write_study(str(tmp_path))
  assert ("commit aaa111, bbb222 (dirty: uncommitted changes); on gpu:NVIDIA H100 80GB HBM3; "
          "`cmd`") in (tmp_path / "STUDY.md").read_text()


def test_a_folder_trained_again_under_its_name_is_cross_tested_again(tmp_path, monkeypatch):
  """Cached rows name the training they came from (run_info.json's first start): after the
  folder is replaced by a new training of the same config (same name), its rows are redone;
  rows cached before they named a training are taken as the folder's."""
  sec = SECTIONS["isd"]
  s = Settings(config=TD3Config(), seeds=(0, 1), out=str(tmp_path), log=None)
  monkeypatch.setattr(runner, "locate", lambda job, out, config, seeds: types.SimpleNamespace(
      path=str(tmp_path / "runs" / job.robot / ("c1" if job.traced else "c0")), finished=True))
  for name in ("c0", "c1"):
    os.makedirs(tmp_path / "runs" / "halfcheetah" / name / "checkpoints" / "1")
  (tmp_path / "runs" / "halfcheetah" / "c0" / "run_info.json").write_text(
      json.dumps([{"started_utc": "2026-12-18T14:47:32+00:00"}]))
  calls, score = [], {"now": 1.0}

  def cross_test(folder, jobs, factor, values, n_episodes):
    calls.append(os.path.basename(folder.path))
    return pd.DataFrame([{"condition": condition_label(dict(j.traced)), "seed": seed,
                          "test_value": v, "test_return": score["now"]}
                         for v in values for j in jobs for seed in s.seeds])
  monkeypatch.setattr(runner.stages, "cross_test", cross_test)

  def gen():
    return runner._generalisation(sec, runner._plan([sec], ["halfcheetah"], s), s)[0]
  gen()
  assert calls == ["c0", "c1"]
  csv = pd.read_csv(tmp_path / "isd" / "generalisation.csv")
  assert dict(zip(csv.folder, csv.trained.fillna(""))) == {"c0": "2026-12-18T14:47:32+00:00",
                                                          "c1": ""}
  gen()
  assert calls == ["c0", "c1"]                   # cached: the same trainings
  (tmp_path / "runs" / "halfcheetah" / "c0" / "run_info.json").write_text(
      json.dumps([{"started_utc": "2026-12-21T14:27:33+00:00"}, {"started_utc": "later"}]))
  score["now"] = 2.0
  rows = gen()
  assert calls == ["c0", "c1", "c0"]             # c0 holds another training now
  assert rows.groupby("folder").test_return.unique().map(list).to_dict() == {
      "c0": [2.0], "c1": [1.0]}
  # rows cached before the column existed stand for whatever the folder holds
  csv = pd.read_csv(tmp_path / "isd" / "generalisation.csv").drop(columns="trained")
  csv.to_csv(tmp_path / "isd" / "generalisation.csv", index=False)
  gen()
  assert calls == ["c0", "c1", "c0"]

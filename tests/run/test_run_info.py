"""run_info.json (issue 15): the commit (and whether the checkout was dirty) of the code that ran,
the command line, versions, XLA settings and devices; a resumed run appends its record and keeps
the first, a replaced run (resume=False) starts the list afresh, a finished run is not touched."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import jax
import pytest

from envdesign_jax import run
from envdesign_jax.run import run_info
from tests.helpers.runs import POINT_MASS, RUN_CFG, RUN_KW


def _sh(cwd, *args):
  return subprocess.run(args, cwd=cwd, capture_output=True, text=True, check=True).stdout.strip()


@pytest.fixture()
def checkout(tmp_path):
  """A git repository holding envdesign_jax/__init__.py, one commit; (root, that commit)."""
  root = tmp_path / "repo"
  (root / "envdesign_jax").mkdir(parents=True)
  (root / "envdesign_jax" / "__init__.py").write_text("x = 1\n")
  (root / "README.md").write_text("a\n")
  _sh(root, "git", "init", "-q")
  _sh(root, "git", "add", ".")
  _sh(root, "git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "one")
  return root, _sh(root, "git", "log", "-1", "--format=%H")


def test_git_state_commit_and_dirty(checkout):
  root, commit = checkout
  clean = run_info.git_state(str(root))
  assert clean == {"commit": commit, "dirty": False, "changes": [], "checkout": str(root)}
  (root / "notes.txt").write_text("untracked outside the package: not dirty\n")
  assert run_info.git_state(str(root))["dirty"] is False
  (root / "envdesign_jax" / "new.py").write_text("# untracked in the package: dirty\n")
  state = run_info.git_state(str(root))
  assert state["dirty"] is True and state["changes"] == ["envdesign_jax/new.py"]
  os.remove(root / "envdesign_jax" / "new.py")
  (root / "README.md").write_text("changed\n")
  state = run_info.git_state(str(root))
  assert state["commit"] == commit and state["dirty"] is True and state["changes"] == ["README.md"]


def test_git_state_outside_a_checkout_is_none(tmp_path, checkout, monkeypatch):
  monkeypatch.delenv(run_info.COMMIT_ENV, raising=False)
  none = {"commit": None, "dirty": None, "changes": None, "checkout": None}
  assert run_info.git_state(str(tmp_path / "nowhere")) == none        # no such folder
  (tmp_path / "plain").mkdir()
  assert run_info.git_state(str(tmp_path / "plain")) == none          # not a repository
  # a package folder inside a repository that does not track it (a venv's site-packages)
  root, _ = checkout
  site = root / "venv" / "site-packages"
  (site / "envdesign_jax").mkdir(parents=True)
  (site / "envdesign_jax" / "__init__.py").write_text("")
  assert run_info.git_state(str(site)) == none


def test_envdesign_commit_is_used_only_where_there_is_no_checkout(tmp_path, checkout,
                                                                  monkeypatch):
  monkeypatch.setenv(run_info.COMMIT_ENV, "abc123")
  assert run_info.git_state(str(tmp_path / "nowhere")) == {
      "commit": "abc123", "dirty": None, "changes": None, "checkout": None}
  root, commit = checkout
  state = run_info.git_state(str(root))
  assert state["commit"] == commit and state["given"] == "abc123"      # the checkout wins
  monkeypatch.setenv(run_info.COMMIT_ENV, commit[:12])                 # the same commit
  assert "given" not in run_info.git_state(str(root))


def test_a_run_records_every_call_and_keeps_the_first(tmp_path, monkeypatch):
  monkeypatch.setenv("JAX_TEST_SETTING_FOR_RUN_INFO", "yes")
  d = str(tmp_path / "r")
  path = os.path.join(d, run_info.FILE)
  part = run.train_run(POINT_MASS, RUN_CFG, run_dir=d, max_periods=1, **RUN_KW)
  assert part.periods_done == 1
  first = run_info.read(d)
  assert len(first) == 1
  rec = first[0]
  assert rec["periods_at_start"] == 0 and rec["periods_at_end"] == 1
  assert rec["started_utc"] <= rec["ended_utc"]
  assert rec["command"] == sys.argv and rec["cwd"] == os.getcwd()
  assert rec["packages"]["jax"] == jax.__version__
  assert rec["packages"]["numpy"] == __import__("numpy").__version__
  assert set(run_info.PACKAGES) <= set(rec["packages"])
  assert rec["env"]["XLA_FLAGS"] == os.environ["XLA_FLAGS"]      # tests/conftest.py sets it
  assert rec["env"]["JAX_TEST_SETTING_FOR_RUN_INFO"] == "yes"
  assert rec["jax_config"]["jax_enable_x64"] == jax.config.jax_enable_x64
  assert [(x["platform"], x["kind"]) for x in rec["devices"]] == [
      (x.platform, x.device_kind) for x in jax.devices()]
  assert rec["git"] == run_info.git_state()
  # timing.json beside it: the machine's CPU shares while the loop trained
  share = json.load(open(os.path.join(d, "timing.json")))["machine_cpu_while_training"]
  if run_info.cpu_times() is None:
    assert share is None                                    # no /proc/stat on this machine
  else:
    assert set(share) == {"busy", "idle", "steal"}
    assert all(0.0 <= v <= 1.0 for v in share.values())
    assert sum(share.values()) == pytest.approx(1.0, abs=2e-4)
  # resumed: the first record kept as it was, the second appended
  rest = run.train_run(POINT_MASS, RUN_CFG, run_dir=d, **RUN_KW)
  assert rest.finished
  both = run_info.read(d)
  n_periods = RUN_CFG.total_steps // RUN_CFG.eval_every
  assert len(both) == 2 and both[0] == rec
  assert both[1]["periods_at_start"] == 1 and both[1]["periods_at_end"] == n_periods
  # finished: nothing rewritten
  saved = open(path, "rb").read()
  run.train_run(POINT_MASS, RUN_CFG, run_dir=d, **RUN_KW)
  assert open(path, "rb").read() == saved
  # replaced (resume=False): the list starts again
  run.train_run(POINT_MASS, RUN_CFG, run_dir=d, max_periods=1, resume=False, **RUN_KW)
  again = run_info.read(d)
  assert len(again) == 1 and again[0]["periods_at_start"] == 0
  assert json.load(open(os.path.join(d, "config.json")))["robot"]     # config.json beside it
  # an unreadable file on resume: kept aside, not lost, and a new list started
  with open(path, "w") as f:
    f.write("{not json")
  logs = []
  run.train_run(POINT_MASS, RUN_CFG, run_dir=d, max_periods=1, **{**RUN_KW, "log": logs.append})
  assert open(path + ".unreadable").read() == "{not json"
  assert [r["periods_at_start"] for r in run_info.read(d)] == [1]
  assert any("unreadable" in line for line in logs), logs


def test_a_run_restarted_from_nothing_starts_afresh(tmp_path):
  """resume=True but no checkpoint to restore (an earlier checkpoint=False call): training
  restarts at period 0, so the earlier call's record is not kept as this run's, nor its
  policy/ export."""
  d = str(tmp_path / "r")
  run.train_run(POINT_MASS, RUN_CFG, run_dir=d, max_periods=1, checkpoint=False, **RUN_KW)
  assert [r["periods_at_start"] for r in run_info.read(d)] == [0]
  first = run_info.read(d)[0]
  policy_dir = os.path.join(d, "policy")
  assert os.path.isdir(policy_dir)                   # the first call ended normally: exported
  seen = []                                          # is the old policy/ there while training?
  run.train_run(POINT_MASS, RUN_CFG, run_dir=d, max_periods=1,
                **{**RUN_KW, "progress_fn": lambda *_: seen.append(os.path.isdir(policy_dir))})
  assert seen and not any(seen)                      # removed at the fresh start
  records = run_info.read(d)
  assert len(records) == 1, records
  assert records[0]["started_utc"] >= first["started_utc"] and records[0] != first
  assert records[0]["periods_at_start"] == 0 and records[0]["periods_at_end"] == 1


def test_the_record_names_the_code_imported_not_a_later_commit(checkout):
  """A study trains for hours in one process; a commit or an edit made meanwhile is not the code
  it runs. A process imports the package from a checkout; the checkout then gets a new commit
  and an edit; the record still names the imported commit, clean, and git_state the new one."""
  root, first = checkout
  shutil.rmtree(root / "envdesign_jax")
  shutil.copytree(os.path.join(run_info.SOURCE_ROOT, "envdesign_jax"), root / "envdesign_jax",
                  ignore=shutil.ignore_patterns("__pycache__"))
  _sh(root, "git", "add", ".")
  _sh(root, "git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "code")
  imported = _sh(root, "git", "log", "-1", "--format=%H")
  where = repr(str(root))
  script = (
      "import json, subprocess, time\n"
      "from envdesign_jax.run import run_info\n"
      f"assert run_info.SOURCE_ROOT == {where}, run_info.SOURCE_ROOT\n"
      f"sh = lambda *a: subprocess.run(a, cwd={where}, check=True, capture_output=True)\n"
      "open('README.md', 'w').write('later\\n')\n"
      "sh('git', '-c', 'user.name=t', '-c', 'user.email=t@t', 'commit', '-qam', 'later')\n"
      "open('README.md', 'w').write('edited\\n')\n"
      "print(json.dumps([run_info.record(time.time(), 0)['git'], run_info.git_state()]))\n"
  )
  out = subprocess.run([sys.executable, "-c", script], cwd=root, capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(root), "JAX_PLATFORMS": "cpu"})
  assert out.returncode == 0, out.stderr
  rec, now = json.loads(out.stdout.splitlines()[-1])
  assert rec == {"commit": imported, "dirty": False, "changes": [], "checkout": str(root)}
  assert now["commit"] not in (imported, first) and now["dirty"] is True


def test_cpu_info_reads_the_model_and_the_vector_isa(tmp_path):
  f = tmp_path / "cpuinfo"
  f.write_text("processor\t: 0\nmodel name\t: AMD EPYC 7B13\nflags\t\t: fpu sse2 avx fma avx2 "
               "avx512f avx512bw\n\nprocessor\t: 1\nmodel name\t: other\nflags\t\t: fpu\n")
  info = run_info.cpu_info(str(f))
  assert info["model"] == "AMD EPYC 7B13"
  assert info["isa"] == ["avx512f", "avx2", "fma", "avx"]        # in ISA's order, first CPU only
  assert info["cores"] == os.cpu_count()
  assert run_info.cpu_info(str(tmp_path / "missing")) == {"model": None, "cores": os.cpu_count(),
                                                          "isa": None}
  here = run_info.record(0.0, 0)["cpu"]
  assert set(here) == {"model", "cores", "isa"} and here["cores"] == os.cpu_count()


def test_cpu_shares_split_the_machine_time_into_busy_idle_and_steal(tmp_path):
  f = tmp_path / "stat"
  f.write_text("cpu  100 20 30 400 5 1 4 40 0 0\ncpu0 50 10 15 200 2 0 2 20 0 0\n")
  before = run_info.cpu_times(str(f))
  assert before == [100, 20, 30, 400, 5, 1, 4, 40]       # the all-CPU line, guest columns left out
  # 200 ticks pass: busy 20+60+10+0+10 = 100, idle 30+10 = 40, steal 60
  after = [120, 80, 40, 430, 15, 1, 14, 100]
  assert run_info.cpu_shares(before, after) == {"busy": 0.5, "idle": 0.2, "steal": 0.3}
  assert run_info.cpu_shares(before, before) is None                # no time passed
  assert run_info.cpu_shares(None, after) is None
  assert run_info.cpu_times(str(tmp_path / "missing")) is None
  (tmp_path / "short").write_text("cpu  1 2 3\n")
  assert run_info.cpu_times(str(tmp_path / "short")) is None
  (tmp_path / "other").write_text("intr 1 2 3 4 5 6 7 8 9\n")
  assert run_info.cpu_times(str(tmp_path / "other")) is None

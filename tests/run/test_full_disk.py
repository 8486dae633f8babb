"""A disk that fills up mid-checkpoint or mid-curves loses nothing (issue 12): the run stops with
one line, curves.csv on disk stays a whole earlier version, and the rerun resumes from the last
intact checkpoint to a curves.csv byte-identical to an uninterrupted run's. The full disk is
simulated: from a chosen write on, writes put down the bytes that still fit, then raise
OSError(ENOSPC), as a real full disk does."""
from __future__ import annotations

import builtins
import errno
import logging
import os

import pytest
from orbax.checkpoint._src.handlers import json_checkpoint_handler as orbax_json

from envdesign_jax.cli import train as cli
from tests.helpers.runs import CLI_ARGS, POINT_MASS

ARGS = CLI_ARGS + ["--seeds", "2", "--segment-evals", "1"]     # 4 periods, a checkpoint each


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
  run_dir = tmp_path_factory.mktemp("ref") / "run"
  assert cli.main(ARGS + ["--run-dir", str(run_dir)], env=POINT_MASS) == 0
  return (run_dir / "curves.csv").read_bytes()


def _no_space(path):
  return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))


class _Full:
  """A file whose writes fail once ``room`` more bytes are written (what fits is written)."""

  def __init__(self, f, room):
    self._f, self._room = f, room

  def write(self, data):
    if len(data) > self._room:
      self._f.write(data[:self._room])
      self._room = 0
      raise _no_space(self._f.name)
    self._room -= len(data)
    return self._f.write(data)

  def __getattr__(self, name):
    return getattr(self._f, name)

  def __enter__(self):
    return self

  def __exit__(self, *exc):
    self._f.close()


def _full_from(prefix, n_whole, room):
  """open() where, of the files named ``prefix``* opened for writing, the first ``n_whole`` are
  written whole and every later one gets ``room`` bytes, then ENOSPC."""
  opened, real_open = [], builtins.open

  def fake_open(path, mode="r", *args, **kwargs):
    f = real_open(path, mode, *args, **kwargs)
    if (not isinstance(path, (str, os.PathLike)) or not any(c in mode for c in "wax+")
        or not os.path.basename(path).startswith(prefix)):
      return f
    opened.append(path)
    return f if len(opened) <= n_whole else _Full(f, room)
  return fake_open


def _orbax_meta_full_from(n_whole, room):
  """orbax's JSON item writer (the checkpoint's "meta", written beside the arrays) hitting a
  full disk from its ``n_whole + 1``-th checkpoint on."""
  calls = []

  async def save_fn(self, x, directory):
    calls.append(directory)
    path = directory / self._filename
    text = orbax_json.json.dumps(x)
    if len(calls) <= n_whole:
      path.write_text(text)
      return
    path.write_text(text[:room])
    raise _no_space(path)
  return save_fn


@pytest.mark.parametrize("where", ["manifest", "orbax", "curves"])
def test_a_full_disk_loses_nothing(where, reference, tmp_path, monkeypatch, capsys, caplog):
  run_dir = tmp_path / "run"
  with monkeypatch.context() as m:
    if where == "manifest":          # the 3rd checkpoint's manifest: 10 bytes fit
      m.setattr(builtins, "open", _full_from("manifest.json", 2, 10))
    elif where == "orbax":           # the 3rd checkpoint, inside orbax's save
      m.setattr(orbax_json.JsonCheckpointHandler, "_save_fn", _orbax_meta_full_from(2, 20))
    else:                            # the 3rd curves.csv: 100 bytes fit
      m.setattr(builtins, "open", _full_from("curves.csv", 2, 100))
    assert cli.main(ARGS + ["--run-dir", str(run_dir)], env=POINT_MASS) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and err[0].startswith(f"error: run folder {run_dir}: No space left"), err
  assert "rerun the same command to resume" in err[0]
  # nothing else reached the log either (orbax logs a failed save's traceback unless held)
  assert not [r for r in caplog.records if r.levelno >= logging.ERROR], caplog.text[:2000]
  # curves.csv on disk: the whole file of an earlier segment (a prefix of the final rows)
  kept = (run_dir / "curves.csv").read_bytes()
  # header, step 0 and 2 rows a period: up to period 2 (curves 3 cut) or 3 (checkpoint 3 cut)
  assert kept.count(b"\n") == (7 if where == "curves" else 9) and reference.startswith(kept)
  assert not (run_dir / "curves.csv.tmp").exists()
  assert cli.main(ARGS + ["--run-dir", str(run_dir)], env=POINT_MASS) == 0
  out = capsys.readouterr().out
  assert "resumed from" in out and "at period 2/4" in out, out
  if where == "manifest":            # the cut checkpoint 3 was found damaged and skipped (orbax
    # never finalised its own cut save: it is not a checkpoint, and orbax replaces it)
    assert "damaged checkpoint" in out and "step 3" in out, out
  assert (run_dir / "curves.csv").read_bytes() == reference

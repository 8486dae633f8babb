"""A run folder is one run: its identity (the options that define the run, config.json's
IDENTITY_KEYS) is checked by every command that writes there, and a lock file keeps out a second
writer while one is at work.

    with RunFolder(run_dir, record, fresh=False) as folder:   # refuses another run or writer
      ...

The lock is ``<run_dir>/.lock``, created with O_EXCL and holding the writer's host and pid; a
lock whose process is gone (same host, pid not alive) is stale and taken over.
"""
from __future__ import annotations

import json
import os
import socket

import jax

from envdesign_jax.robots import run_robot
from envdesign_jax.run.representation import same_actor
from envdesign_jax.td3.config import TD3Config

# what must match for a command to write into a folder that holds a run
# ("asset": robots.asset_digest, the physics of assets/<robot>.xml the run was trained on;
# "env": run.programs.env_identity, the EnvConfig and EnvParams of an env object's run)
IDENTITY_KEYS = ("robot", "asset", "env", "td3", "seeds", "env_kwargs", "eval_kwargs",
                 "conditions", "curriculum", "representation")
# keys whose absence means "not known" (a record from before they existed, or a run they do not
# describe), never a difference
_KNOWN_IF_GIVEN = ("asset", "env")
LOCK = ".lock"
_MISSING = {"curriculum": {}, "representation": None}       # records before these existed


def norm(x):
  """``x`` as it reads back from json (tuples as lists, keys as strings): the form in which
  records and conditions are compared."""
  return json.loads(json.dumps(x))


_TD3_DEFAULTS = norm(TD3Config().to_dict())


def _td3_filled(td3):
  """A record's TD3 settings with the fields added since it was written at their defaults
  (which are what those runs did: a new field's default keeps the old program)."""
  if not isinstance(td3, dict):
    return td3
  return {**{k: v for k, v in _TD3_DEFAULTS.items() if k not in td3}, **td3}


def _differs(old: dict, record: dict, key: str) -> bool:
  if key in _KNOWN_IF_GIVEN and None in (old.get(key), record.get(key)):
    return False            # e.g. a record from before "asset" existed: its physics not known
  a, b = (norm(r.get(key, _MISSING.get(key))) for r in (old, record))
  if key == "td3":
    a, b = _td3_filled(a), _td3_filled(b)
  # a representation by the actor it names, wherever its folder lay (run.representation)
  return not same_actor(a, b) if key == "representation" else a != b


_UNSET = object()


def field_diff(old, new, prefix: str = "") -> list[str]:
  """Where two json values differ, field by field into dicts: ["td3.hidden_sizes folder
  [256, 256] vs this [32, 32]", ...] (one entry for values that are not both dicts)."""
  if isinstance(old, dict) and isinstance(new, dict):
    return [d for k in sorted({**old, **new}, key=str)
            for d in field_diff(old.get(k, _UNSET), new.get(k, _UNSET),
                                f"{prefix}.{k}" if prefix else str(k))]
  if old == new:
    return []
  return [f"{prefix} folder {'not set' if old is _UNSET else repr(old)} vs this "
          f"{'not set' if new is _UNSET else repr(new)}"]


def env_diff(old: dict, new: dict) -> str:
  """The fields in which two records' "env" (run.programs.env_identity) differ, as
  "params.kappa folder 0.5 vs this 0.3"."""
  return "; ".join(field_diff(norm(old), norm(new))) or "its fields"


def _shown(key: str, old: dict, record: dict) -> str:
  """How check_identity names a differing IDENTITY_KEY: its differing fields for a dict."""
  a, b = norm(old.get(key, _MISSING.get(key))), norm(record.get(key))
  if key == "env":
    return f"env: an env object made otherwise, {env_diff(a, b)}"
  if key == "td3":
    a, b = _td3_filled(a), _td3_filled(b)
  if isinstance(a, dict) and isinstance(b, dict):
    return "; ".join(field_diff(a, b, key))
  return f"{key}: folder {a!r} vs this {b!r}"


def identity_diff(old: dict, record: dict) -> list[str]:
  """The IDENTITY_KEYS in which two config.json records differ."""
  return [k for k in IDENTITY_KEYS if _differs(old, record, k)]


def read_record(run_dir: str) -> dict | None:
  """config.json of ``run_dir``, or None when there is none; a clear error when unreadable."""
  path = os.path.join(run_dir, "config.json")
  if not os.path.exists(path):
    return None
  try:
    with open(path) as f:
      return json.load(f)
  except (OSError, ValueError) as e:
    raise ValueError(f"{path} is unreadable ({type(e).__name__}: {e}); choose another run "
                     "folder or remove it") from None


def check_identity(run_dir: str, record: dict) -> None:
  """Refuses a folder that holds another run (its config.json differs in an IDENTITY_KEY)."""
  old = read_record(run_dir)
  if old is None:
    return
  diff = identity_diff(old, record)
  if diff:
    shown = "; ".join(_shown(k, old, record) for k in diff[:3])
    why = (f" (asset: its runs were trained on another assets/"
           f"{run_robot(record.get('robot'), record)}.xml, "
           "other physics)") if "asset" in diff else ""
    raise ValueError(f"{run_dir} holds a different run (differs in {diff}: {shown}){why}; "
                     "choose another run folder (--run-dir / --name) or pass resume=False "
                     "(--no-resume) to replace it")


def write_record(run_dir: str, record: dict, resumed: bool) -> None:
  """Writes config.json. A resumed run of a folder written before "asset" (or "env") existed
  keeps none: its earlier part trained on physics not known, which today's would misstate."""
  old = read_record(run_dir) if resumed else None
  if old is not None:
    record = {k: v for k, v in record.items()
              if not (k in _KNOWN_IF_GIVEN and old.get(k) is None and v is not None)}
  with open(os.path.join(run_dir, "config.json"), "w") as f:
    json.dump(record, f, indent=2)


def _alive(pid: int) -> bool:
  try:
    os.kill(pid, 0)
  except ProcessLookupError:
    return False
  except PermissionError:
    return True
  return True


class RunFolderLock:
  """An O_EXCL lock file in a run folder (process 0 of a run takes it; the others do not)."""

  def __init__(self, run_dir: str):
    self.path = os.path.join(run_dir, LOCK)
    self.held = False

  def _owner(self) -> tuple[str, int] | None:
    try:
      with open(self.path) as f:
        d = json.load(f)
      return str(d["host"]), int(d["pid"])
    except (OSError, ValueError, KeyError, TypeError):
      return None

  def acquire(self) -> RunFolderLock:
    if jax.process_index() != 0:
      return self
    me = {"host": socket.gethostname(), "pid": os.getpid()}
    for _ in range(2):
      try:
        fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
      except FileExistsError:
        owner = self._owner()
        stale = owner is not None and owner[0] == me["host"] and not _alive(owner[1])
        if owner is not None and owner == (me["host"], me["pid"]):
          raise ValueError(f"{os.path.dirname(self.path)} is already being written by this "
                           "process (a train_run inside a train_run?)") from None
        if stale:
          os.remove(self.path)            # the writer is gone (killed): take the folder over
          continue
        who = f"process {owner[1]} on {owner[0]}" if owner else "another process"
        raise ValueError(f"{os.path.dirname(self.path)} is in use by {who} (lock {self.path}); "
                         "wait for it to finish, or remove the lock file if that process is "
                         "gone") from None
      with os.fdopen(fd, "w") as f:
        json.dump(me, f)
      self.held = True
      return self
    raise ValueError(f"could not take the lock {self.path}")

  def release(self):
    if self.held and self._owner() == (socket.gethostname(), os.getpid()):
      os.remove(self.path)
    self.held = False

  def __enter__(self):
    return self.acquire()

  def __exit__(self, *exc):
    self.release()

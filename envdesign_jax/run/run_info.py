"""run_info.json: where, from what and how a run was made, beside config.json in its folder.

The file is a JSON list with one record per ``train_run`` call that trained in the folder,
oldest first: the first call's record is never lost when the run is resumed (a resumed call
appends its own), and a call that restores nothing (``resume=False``/``--no-resume``, which
replaces the run, or a folder whose earlier calls left no checkpoint) starts the list afresh.
A call that finds the run finished writes nothing. Each record holds:

    started_utc, ended_utc      the call's start and end (ISO 8601; ended_utc is None until the
                                call ends without an error)
    periods_at_start, periods_at_end   evaluation periods done before / after the call
    command, cwd                sys.argv and the working directory
    hostname, python, platform
    cpu                         {"model", "cores", "isa"}: the CPU's model name and which of
                                ISA's vector instruction sets it has (from /proc/cpuinfo; None where
                                unreadable): CPU training speed depends on them
    git                         {"commit", "dirty", "changes", "checkout"} of the git checkout the
                                package was imported from, as it was at import; all None when
                                it is not one (an installed wheel), except commit, which is
                                then $ENVDESIGN_COMMIT where that is set (COMMIT_ENV); "given":
                                that variable where it names another commit than the checkout
    packages                    versions of the packages the numbers depend on (None: absent)
    env                         XLA_FLAGS and the other JAX / XLA settings of the environment
    jax_config                  the jax.config values that change numerics or compilation
    devices                     every device JAX sees (id, platform, kind, process)

Only process 0 writes it.
"""
from __future__ import annotations

import datetime
import importlib.metadata
import json
import os
import platform
import socket
import subprocess
import sys
from collections.abc import Callable
from typing import Any

import jax

from envdesign_jax.run.files import write_json

FILE = "run_info.json"
PACKAGES = ("envdesign_jax", "jax", "jaxlib", "jax-cuda12-plugin", "jax-cuda12-pjrt", "mujoco",
            "mujoco-mjx", "brax", "flax", "optax", "orbax-checkpoint", "chex", "numpy")
ENV_PREFIXES = ("JAX_", "XLA_", "TF_CPP_")
ENV_NAMES = ("XLA_FLAGS", "CUDA_VISIBLE_DEVICES", "NVIDIA_TF32_OVERRIDE")
JAX_CONFIG = ("jax_enable_x64", "jax_default_matmul_precision", "jax_default_prng_impl",
              "jax_threefry_partitionable", "jax_platforms", "jax_compilation_cache_dir")
# the checkout's root: the folder that holds this package (envdesign_jax/run/ -> two up)
SOURCE_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MAX_CHANGES = 20
# vector instruction sets that change how fast XLA's CPU code runs (the /proc/cpuinfo flag names)
ISA = ("avx512f", "avx512_bf16", "avx512_vnni", "amx_tile", "avx2", "fma", "avx")
# the commit of the code where it runs from no git checkout: a device machine gets a copy of the
# working tree or a wheel, and the GPU study's command passes the sha (experiments/gpu/README.md)
COMMIT_ENV = "ENVDESIGN_COMMIT"


def _git(root: str, *args: str) -> str:
  return subprocess.run(["git", "-C", root, *args], capture_output=True, text=True, timeout=20,
                        check=True).stdout


def git_state(root: str = SOURCE_ROOT) -> dict:
  """The commit of the git checkout at ``root`` holding envdesign_jax/__init__.py as a tracked
  file, whether it is dirty (a tracked file changed, or an untracked file under envdesign_jax/)
  and the first changed paths. All None when ``root`` is no such checkout (an installed wheel;
  a venv inside some repository, whose site-packages are not tracked) or git is missing; only
  there, commit is $ENVDESIGN_COMMIT where that is set (checkout stays None: nothing checked it).
  A real checkout always wins over the variable; where both are there and name other commits
  (a device's copy of a working tree beside a git folder it did not update), "given" keeps
  the variable's, so that the record shows both."""
  none = {"commit": os.environ.get(COMMIT_ENV) or None, "dirty": None, "changes": None,
          "checkout": None}
  try:
    _git(root, "ls-files", "--error-unmatch", "envdesign_jax/__init__.py")
    commit = _git(root, "rev-parse", "HEAD").strip()
    status = _git(root, "status", "--porcelain", "--untracked-files=all")
  except (OSError, subprocess.SubprocessError):
    return none
  changes = [ln[3:] for ln in status.splitlines()
             if ln and (not ln.startswith("??") or ln[3:].startswith("envdesign_jax/"))]
  out = {"commit": commit, "dirty": bool(changes), "changes": changes[:MAX_CHANGES],
         "checkout": root}
  given = os.environ.get(COMMIT_ENV)
  if given and not commit.startswith(given):
    out["given"] = given
  return out


# the checkout's state when this module was imported, i.e. of the code this process runs
_SOURCE_STATE = git_state()


def source_state() -> dict:
  """git_state() of this package's checkout as it was when the package was imported: a commit
  or an edit made while a long call trains (a study runs for hours) is not the code it runs."""
  return {k: list(v) if isinstance(v, list) else v for k, v in _SOURCE_STATE.items()}


def package_versions(names=PACKAGES) -> dict:
  out = {}
  for name in names:
    try:
      out[name] = importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
      out[name] = None
  return out


def cpu_info(path: str = "/proc/cpuinfo") -> dict:
  """{"model", "cores", "isa"}: the first CPU's model name and which of ``ISA`` its flags list
  (model and isa None where ``path`` cannot be read, as on a machine without /proc)."""
  model = flags = None
  try:
    with open(path) as f:
      for line in f:
        key, _, value = line.partition(":")
        key = key.strip()
        if key == "model name" and model is None:
          model = value.strip()
        elif key == "flags" and flags is None:
          flags = set(value.split())
        if model is not None and flags is not None:
          break
  except OSError:
    pass
  return {"model": model, "cores": os.cpu_count(),
          "isa": None if flags is None else [x for x in ISA if x in flags]}


# the first line of /proc/stat: the machine's CPU time since boot, in ticks, in this order
CPU_FIELDS = ("user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal")


def cpu_times(path: str = "/proc/stat") -> list[int] | None:
  """The machine's CPU ticks since boot per CPU_FIELDS (all CPUs together); None where ``path``
  cannot be read or does not start with a "cpu" line of at least 8 numbers."""
  try:
    with open(path) as f:
      head = f.readline().split()
    if head[:1] != ["cpu"] or len(head) < 1 + len(CPU_FIELDS):
      return None
    return [int(x) for x in head[1:1 + len(CPU_FIELDS)]]
  except (OSError, ValueError):
    return None


def cpu_shares(before: list[int] | None, after: list[int] | None) -> dict | None:
  """Where the machine's CPU time went between two cpu_times() readings, as fractions of it:
  "busy" (user, nice, system, irq, softirq: every process, not only this one), "idle" (idle,
  iowait) and "steal" (time the hypervisor gave to other guests: a virtual machine whose steal
  is high trains slower with the same code). None when either reading is missing or no time
  passed."""
  if before is None or after is None:
    return None
  d = dict(zip(CPU_FIELDS, (b - a for a, b in zip(before, after))))
  total = sum(d.values())
  if total <= 0:
    return None
  busy = d["user"] + d["nice"] + d["system"] + d["irq"] + d["softirq"]
  return {"busy": round(busy / total, 4), "idle": round((d["idle"] + d["iowait"]) / total, 4),
          "steal": round(d["steal"] / total, 4)}


def _now() -> str:
  return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def record(started: float, periods_at_start: int) -> dict:
  """This process's run_info record (``started``: the call's time.time() at its start)."""
  env = {k: v for k, v in sorted(os.environ.items()) if k.startswith(ENV_PREFIXES)}
  env.update({k: os.environ.get(k) for k in ENV_NAMES})
  return {
      "started_utc": datetime.datetime.fromtimestamp(started, datetime.UTC)
      .isoformat(timespec="seconds"),
      "ended_utc": None, "periods_at_start": int(periods_at_start), "periods_at_end": None,
      "command": list(sys.argv), "cwd": os.getcwd(), "hostname": socket.gethostname(),
      "python": platform.python_version(), "platform": platform.platform(), "cpu": cpu_info(),
      "git": source_state(), "packages": package_versions(), "env": env,
      "jax_config": {k: getattr(jax.config, k) for k in JAX_CONFIG},
      "devices": [{"id": d.id, "platform": d.platform, "kind": d.device_kind,
                   "process": d.process_index} for d in jax.devices()],
  }


def _path(run_dir: str) -> str:
  return os.path.join(run_dir, FILE)


def read(run_dir: str) -> list[dict]:
  """The records of ``run_dir`` (oldest first); [] when there is no run_info.json."""
  path = _path(run_dir)
  if not os.path.exists(path):
    return []
  with open(path) as f:
    records = json.load(f)
  if not isinstance(records, list) or not all(isinstance(r, dict) for r in records):
    raise ValueError(f"{path}: expected a JSON list of records, got {type(records).__name__}")
  return records


def start(run_dir: str, started: float, periods_at_start: int, fresh: bool,
          log: Callable[[str], Any]):
  """Appends this call's record to run_info.json (``fresh``: a replaced run, the list restarts).
  An unreadable file is kept aside as run_info.json.unreadable, with a warning, not lost."""
  if jax.process_index() != 0:
    return
  rec = record(started, periods_at_start)
  records = []
  if not fresh:
    try:
      records = read(run_dir)
    except (OSError, ValueError) as e:
      os.replace(_path(run_dir), _path(run_dir) + ".unreadable")
      log(f"warning: {_path(run_dir)} was unreadable ({type(e).__name__}: {e}); kept as "
          f"{FILE}.unreadable, a new list started")
  write_json(_path(run_dir), records + [rec])


def finish(run_dir: str, periods_at_end: int):
  """Completes the last record: the call's end time and the periods done."""
  if jax.process_index() != 0:
    return
  records = read(run_dir)
  if records:
    records[-1].update(ended_utc=_now(), periods_at_end=int(periods_at_end))
    write_json(_path(run_dir), records)

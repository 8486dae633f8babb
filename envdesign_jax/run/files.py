"""Files written whole or not at all: into ``<path>.tmp``, flushed to disk, then renamed onto
``path``, so that a reader (or a run cut off mid-write) never sees half a file."""
from __future__ import annotations

import json
import os


def replace_file(path: str, write, mode: str = "w"):
  """``write(file)`` into ``path + ".tmp"``, flushed to disk, then renamed onto ``path``; the
  temporary file is removed when the write fails."""
  tmp = path + ".tmp"
  try:
    text = dict(encoding="utf-8", newline="") if "b" not in mode else {}
    with open(tmp, mode, **text) as f:
      write(f)
      f.flush()
      os.fsync(f.fileno())
    os.replace(tmp, path)
  except BaseException:
    if os.path.exists(tmp):
      os.remove(tmp)
    raise


def write_json(path: str, obj):
  """``obj`` as indented JSON (what json cannot encode as its str()), through replace_file."""
  replace_file(path, lambda f: json.dump(obj, f, indent=2, default=str))

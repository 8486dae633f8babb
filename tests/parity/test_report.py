"""The parity report's text: ``--merge`` regenerates some robots' tables and keeps the others'
as the file has them (report.tables_of), byte for byte."""
from __future__ import annotations

import dataclasses
import json
import os

import pytest

from envdesign_jax.parity.bridge import ROBOTS
from envdesign_jax.parity.report import main, report, tables_of
from envdesign_jax.parity.rows import Row, table

pytestmark = pytest.mark.parity


def _rows(value: float) -> list[Row]:
  return [Row("1 model", "total mass", "1.0", f"{value}", abs(value - 1.0), 1e-3,
              abs(value - 1.0) <= 1e-3),
          Row("6 contact", "fall step", "45", "111", 66.0, None, None)]


def test_tables_round_trip_and_merge_keeps_the_other_robots():
  old = report({"hopper": _rows(1.0), "walker2d": _rows(1.0005), "ant": _rows(1.2)})
  tables = tables_of(old)
  assert list(tables) == ["hopper", "walker2d", "ant"]
  assert tables["walker2d"] == table(_rows(1.0005))
  assert report(tables) == old                       # the file comes back byte for byte
  tables["ant"] = _rows(1.0)                         # one robot regenerated
  new = report(tables)
  assert tables_of(new)["ant"] == table(_rows(1.0)) and "FAIL" not in tables_of(new)["ant"]
  assert tables_of(old)["ant"] != tables_of(new)["ant"]
  assert {r: tables_of(new)[r] for r in ("hopper", "walker2d")} == \
      {r: tables_of(old)[r] for r in ("hopper", "walker2d")}


def test_merge_errors(tmp_path, capsys):
  with pytest.raises(ValueError, match="no robot table"):
    tables_of("# PARITY\n\nno tables here\n")
  with pytest.raises(SystemExit):
    main(["--robot", "hopper", "--merge"])           # no --out to merge into
  assert "--merge needs --out" in capsys.readouterr().err


def test_render_merge_replaces_one_robot_in_the_file(tmp_path):
  """``--render ROWS.json --out FILE --merge``: the rows' robot re-rendered into FILE, the other
  robots' tables untouched, the robots in the report's order."""
  out, rows = tmp_path / "PARITY.md", tmp_path / "rows.json"
  out.write_text(report({"hopper": _rows(1.0), "ant": _rows(1.2)}))
  rows.write_text(json.dumps({"walker2d": [dataclasses.asdict(r) for r in _rows(1.0005)],
                              "ant": [dataclasses.asdict(r) for r in _rows(1.0)]}))
  assert main(["--render", str(rows), "--out", str(out), "--merge"]) == 0
  assert out.read_text() == report({"hopper": table(_rows(1.0)), "walker2d": _rows(1.0005),
                                    "ant": _rows(1.0)})


def test_committed_report_has_the_current_prose_and_no_failure():
  """PARITY.md as committed: the prose of parity/text.py around a table for every robot (a
  note edited in text.py but not re-rendered fails here), and no asserted row outside its bound."""
  path = os.path.join(os.path.dirname(__file__), "..", "..", "PARITY.md")
  with open(path) as f:
    committed = f.read()
  tables = tables_of(committed)
  assert list(tables) == list(ROBOTS)
  assert report(tables) == committed
  assert not [t for t in tables.values() if "| FAIL |" in t]

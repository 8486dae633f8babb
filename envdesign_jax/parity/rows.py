"""A row of the parity report and the table it is printed in."""
from __future__ import annotations

import dataclasses

import numpy as np

HEADER = ["check", "quantity", "PyBullet", "port (MJX)", "error", "bound", "status"]


@dataclasses.dataclass
class Row:
  """``ok`` is None where the row is reported but not asserted."""

  check: str
  quantity: str
  bullet: str
  port: str
  error: float | None
  bound: float | None
  ok: bool | None

  def fmt(self):
    e = "" if self.error is None else f"{self.error:.3g}"
    b = "" if self.bound is None else f"{self.bound:.3g}"
    ok = {True: "ok", False: "FAIL", None: "report"}[self.ok]
    return [self.check, self.quantity, self.bullet, self.port, e, b, ok]


def row(check, qty, bullet, port, err, bound, assert_=True) -> Row:
  """A Row, asserted (``err <= bound``) unless ``bound`` is None or ``assert_`` is False."""
  ok = None if (bound is None or not assert_) else bool(err is not None and err <= bound)
  return Row(check, qty, bullet, port, None if err is None else float(err), bound, ok)


def table(rows) -> str:
  """The rows as a markdown table."""
  lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
  for r in rows:
    lines.append("| " + " | ".join(str(c).replace("|", "/") for c in r.fmt()) + " |")
  return "\n".join(lines)


def short(a) -> str:
  """The first six entries of ``a``, 4 digits each."""
  return "[" + " ".join(f"{x:.4g}" for x in a[:6]) + (" ...]" if len(a) > 6 else "]")


def span(x) -> str:
  """[min, max] of ``x``, 3 digits."""
  return f"[{np.min(x):.3g}, {np.max(x):.3g}]"

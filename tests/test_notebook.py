"""notebooks/quickstart.ipynb runs top to bottom on the CPU (nbclient, a fresh kernel) and its
cells print what they claim: the sweep's progress_fn lines, the run folder's files, a drawn
frame."""
from __future__ import annotations

import os

import pytest

nbclient = pytest.importorskip("nbclient")
nbformat = pytest.importorskip("nbformat")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NOTEBOOK = os.path.join(ROOT, "notebooks", "quickstart.ipynb")


def _text(cell) -> str:
  out = []
  for o in cell.get("outputs", []):
    out.append(o.get("text", "") or str(o.get("data", {}).get("text/plain", "")))
  return "".join(out)


def test_quickstart_notebook_runs():
  nb = nbformat.read(NOTEBOOK, as_version=4)
  # this checkout's envdesign_jax first (the kernel starts in notebooks/)
  path = os.pathsep.join([ROOT] + [p for p in [os.environ.get("PYTHONPATH")] if p])
  env = {**os.environ, "JAX_PLATFORMS": "cpu", "PYTHONPATH": path}
  client = nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                                   resources={"metadata": {"path": os.path.dirname(NOTEBOOK)}})
  client.execute(env=env)
  code = [c for c in nb.cells if c.cell_type == "code"]
  texts = [_text(c) for c in code]
  assert "kappa=1.0: initial joint angles" in texts[2]
  assert texts[3].count("progress_fn:") == 3                     # evaluations at 0, 1000, 2000
  for name in ("curves.csv", "episodes.csv", "policy", "summary.md"):
    assert name in texts[3]
  assert "| kappa=0.5 | 2 | 2000 |" in texts[4]
  assert any(o.get("output_type") == "display_data" and "image/png" in o.get("data", {})
             for o in code[5].outputs)

"""The package as a user gets it (issue 15): a wheel that holds the robot models, the licences and
the console scripts, loadable when installed (not editable) outside the repository; and quiet:
no third-party notices on ``import envdesign_jax`` or in any command's ``--help``.
tools/check_wheel.sh (CI) goes further: a fresh venv with the dependencies, training included."""
from __future__ import annotations

import ctypes.util
import importlib.util
import os
import re
import subprocess
import sys
import tomllib
import zipfile

import pytest

from envdesign_jax import quiet_imports
from envdesign_jax.robots import ROBOTS, SOURCE_ASSETS_DIR

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# what mujoco-mjx 3.17 prints on import without the optional warp backend (quiet_imports.py)
WARP_NOTICE = re.compile(r"Failed to import (warp|mujoco_warp)")
SCRIPTS = tomllib.load(open(os.path.join(REPO, "pyproject.toml"), "rb"))["project"]["scripts"]


def _run(code, cwd=REPO, env=None):
  return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                        timeout=300, env={**os.environ, **(env or {})})


def test_the_warp_notice_exists_without_the_filter():
  """mujoco.mjx imported bare still prints the notices, so the checks below can fail."""
  if importlib.util.find_spec("warp") is not None:
    pytest.skip("warp is installed: mujoco.mjx prints no notice to filter")
  r = _run("import mujoco.mjx")
  assert r.returncode == 0, r.stderr
  assert len(WARP_NOTICE.findall(r.stdout)) == 2, r.stdout


def test_only_the_absent_warp_notices_are_dropped():
  text = ("Failed to import warp: No module named 'warp'\n"
          "Failed to import mujoco_warp: No module named 'warp'\n"
          "Failed to import warp: CUDA driver version is insufficient\n"
          "another line\n")
  assert quiet_imports._passed_on(text) == ("Failed to import warp: CUDA driver version is "
                                            "insufficient\nanother line\n")


def test_import_is_silent():
  r = _run("import envdesign_jax")
  assert r.returncode == 0, r.stderr
  assert (r.stdout, r.stderr) == ("", "")


def test_console_scripts_declared():
  assert SCRIPTS == {"envdesign-train": "envdesign_jax.cli.train:main",
                     "envdesign-eval": "envdesign_jax.cli.evaluate:main",
                     "envdesign-parity": "envdesign_jax.parity.report:main",
                     "envdesign-study": "envdesign_jax.study.__main__:main"}


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_help_of_every_console_script_works_and_is_quiet(script):
  """The entry point called as the installed script calls it (sys.argv[0] the script's name)."""
  module, func = SCRIPTS[script].split(":")
  r = _run(f"import sys; sys.argv = [{script!r}, '--help']; from {module} import {func}; "
           f"sys.exit({func}())")
  assert r.returncode == 0, r.stderr
  assert r.stdout.startswith("usage: ") and "--help" in r.stdout, r.stdout
  assert not WARP_NOTICE.search(r.stdout + r.stderr) and r.stderr == "", r.stdout + r.stderr


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
  """The wheel, built once (pip wheel, no deps) from a clean copy of the tracked and unignored
  files, so that nothing stale from an earlier build/ reaches it."""
  src = tmp_path_factory.mktemp("src")
  files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO, check=True,
                         capture_output=True, text=True).stdout.split()
  for f in files:
    if os.path.isfile(os.path.join(REPO, f)):
      os.makedirs(src / os.path.dirname(f), exist_ok=True)
      with open(os.path.join(REPO, f), "rb") as a, open(src / f, "wb") as b:
        b.write(a.read())
  out = tmp_path_factory.mktemp("wheel")
  r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out),
                      str(src)], capture_output=True, text=True, timeout=600)
  assert r.returncode == 0, r.stdout + r.stderr
  (whl,) = out.glob("envdesign_jax-*.whl")
  return whl


def test_the_wheel_holds_the_assets_licences_and_scripts(wheel):
  with zipfile.ZipFile(wheel) as z:
    names = set(z.namelist())
    for spec in ROBOTS.values():
      with open(os.path.join(SOURCE_ASSETS_DIR, spec.asset), "rb") as f:
        assert z.read(f"envdesign_jax/assets/{spec.asset}") == f.read(), spec.asset
    assert "envdesign_jax/py.typed" in names
    info = next(n.split("/")[0] for n in names if n.endswith(".dist-info/METADATA"))
    assert {f"{info}/licenses/LICENSE", f"{info}/licenses/NOTICE"} <= names
    entry = z.read(f"{info}/entry_points.txt").decode()
    meta = z.read(f"{info}/METADATA").decode()
  for script, target in SCRIPTS.items():
    assert f"{script} = {target}" in entry
  assert "Requires-Python: >=3.11" in meta and "Python :: 3.12" in meta
  tracked = subprocess.run(["git", "ls-files", "envdesign_jax"], cwd=REPO, check=True,
                           capture_output=True, text=True).stdout.split()
  assert {f for f in tracked if f.endswith(".py")} <= names
  assert not any(n.startswith(("tests/", "tools/", "assets/", "benchmarks/")) for n in names)


def test_the_installed_wheel_loads_its_own_assets(wheel, tmp_path):
  """Installed (not editable) into a folder outside the repository and run from another one:
  ASSETS_DIR is the packaged copy and every robot's MuJoCo model loads from it."""
  target = tmp_path / "site"
  r = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                      str(target), str(wheel)], capture_output=True, text=True, timeout=300)
  assert r.returncode == 0, r.stdout + r.stderr
  code = ("import mujoco, envdesign_jax.robots as R\n"
          "print(R.ASSETS_DIR)\n"
          "for s in R.ROBOTS.values():\n"
          "  print(s.name, mujoco.MjModel.from_xml_path(s.asset_path).nu)")
  r = _run(code, cwd=str(tmp_path), env={"PYTHONPATH": str(target)})
  assert r.returncode == 0, r.stderr
  lines = r.stdout.split("\n")
  assert lines[0] == str(target / "envdesign_jax" / "assets")
  assert lines[1:1 + len(ROBOTS)] == [f"{s.name} {s.action_size}" for s in ROBOTS.values()]


@pytest.mark.parametrize("egl_found, expected", [(True, "egl"), (False, "disable")])
def test_the_opengl_backend_without_a_display(egl_found, expected):
  """No display, MUJOCO_GL unset: EGL where libEGL is found, else 'disable', and the import still
  works (mujoco >= 4 imports its renderer on import; PyOpenGL without libEGL raises there)."""
  if egl_found and ctypes.util.find_library("EGL") is None:
    pytest.skip("this machine has no libEGL: choosing egl here would crash the import, as it "
                "should (the case the 'disable' choice exists for)")
  lookup = "'/usr/lib/libEGL.so.1'" if egl_found else "None"
  code = ("import os, ctypes.util\n"
          "os.environ.pop('DISPLAY', None); os.environ.pop('MUJOCO_GL', None)\n"
          "real = ctypes.util.find_library\n"
          f"ctypes.util.find_library = lambda n: {lookup} if n == 'EGL' else real(n)\n"
          "import envdesign_jax\n"
          "print('MUJOCO_GL', os.environ['MUJOCO_GL'])")
  r = _run(code)
  assert r.returncode == 0, r.stderr[-3000:]
  assert f"MUJOCO_GL {expected}" in r.stdout, r.stdout

"""Shim: ``python tools/build_assets.py ARGS`` runs ``python -m tools.build_assets ARGS``."""
import os
import runpy
import sys

sys.path[0] = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
runpy.run_module("tools.build_assets", run_name="__main__", alter_sys=True)

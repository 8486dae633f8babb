"""Build the MuJoCo MJCF assets (assets/*.xml) from the PyBullet locomotion originals.

Run:  python -m tools.build_assets [--skip-mjx] [--only hopper,ant] [--out DIR]

Each ORIGINAL PyBullet env class is loaded from the pybullet wheel (envdesign_jax/parity/bridge.py),
its multibody read exactly as PyBullet built it (extract.py), geometry taken from the source MJCF
in pybullet_data/mjcf/ (source.py) placed in PyBullet's link frames (assemble.py), and one MJCF
written per robot (writer.py, collisions.py). The result is then verified against PyBullet and the
build fails loudly (non-zero exit) on any mismatch:
  1. masses, diagonal inertias, totals, joint order / axes / ranges / torque limits;
  2. forward kinematics at random configurations (link COM, COM-frame orientation, part sites)
     (verify_model.py), and which link pairs are in contact, self and floor (verify_dynamics.py);
  3. the model loads in MJX and 200 mjx.step calls stay finite; resting torso height after
     2 s of zero action in MuJoCo vs PyBullet.
"""
from __future__ import annotations

import argparse
import os
import sys

import mujoco

from envdesign_jax.parity import bridge
from envdesign_jax.robots import ROBOTS, SOURCE_ASSETS_DIR, get_robot
from tools.build_assets.assemble import assemble
from tools.build_assets.collisions import compute_excludes, pair_counts
from tools.build_assets.extract import extract
from tools.build_assets.options import BuildError
from tools.build_assets.source import parse_source
from tools.build_assets.verify_dynamics import resting_height, verify_contacts, verify_mjx
from tools.build_assets.verify_model import verify_fk, verify_static
from tools.build_assets.writer import write_xml


def build_one(key, data_path, out, skip_mjx):
  """Builds, writes (to ``out``/<key>.xml) and verifies one robot; returns its report row."""
  src_name = get_robot(key).source_mjcf
  env = bridge.load_original(key)
  pb = extract(env, key)
  src = parse_source(os.path.join(data_path, "mjcf", src_name))
  bodies, world_sites = assemble(pb, src)
  # first pass without excludes to find what MuJoCo's filter lets through
  xml = write_xml(key, pb, src, src_name, bodies, world_sites, [], {"self": "?", "floor": "?"})
  m0 = mujoco.MjModel.from_xml_string(xml)
  excludes = compute_excludes(m0)
  xml = write_xml(key, pb, src, src_name, bodies, world_sites, excludes,
                  {"self": "?", "floor": "?"})
  m1 = mujoco.MjModel.from_xml_string(xml)
  counts = pair_counts(m1)
  xml = write_xml(key, pb, src, src_name, bodies, world_sites, excludes, counts)
  path = os.path.join(out, f"{key}.xml")
  with open(path, "w") as f:
    f.write(xml)
  m = mujoco.MjModel.from_xml_path(path)
  report = {"key": key, "excludes": len(excludes), "pairs_self": counts["self"],
            "pairs_floor": counts["floor"]}
  verify_static(key, m, pb, bodies, report)
  verify_fk(key, m, env, pb, bodies, report)
  verify_contacts(key, m, env, pb, bodies, report)
  report["z_pb"], report["z_mj"] = resting_height(key, m, env, pb, bodies)
  report["z_mjx"] = None if skip_mjx else verify_mjx(path)
  if report["z_mjx"] is not None:
    print(f"  {key}: MJX 200 steps: torso z {report['z_mjx'][0]:.4f} "
          f"(CPU mujoco {report['z_mjx'][1]:.4f}), max |qpos MJX - CPU| {report['z_mjx'][2]:.2e}")
  env.close()
  return report


def main():
  """Builds every robot (or --only some), prints the verification table; exit 1 on a failure."""
  ap = argparse.ArgumentParser()
  ap.add_argument("--skip-mjx", action="store_true")
  ap.add_argument("--only", default="")
  ap.add_argument("--out", default=SOURCE_ASSETS_DIR,
                  help="folder to write <robot>.xml into (default: the repository's assets/)")
  args = ap.parse_args()
  keys = [k for k in ROBOTS if not args.only or k in args.only.split(",")]
  os.makedirs(args.out, exist_ok=True)
  data_path = bridge.data_path()
  reports = []
  failed = False
  for key in keys:
    try:
      reports.append(build_one(key, data_path, args.out, args.skip_mjx))
      print(f"{key}: ok")
    except BuildError as e:
      failed = True
      print(f"FAIL {key}: {e}")
  print()
  hdr = (f"{'robot':12s} {'bodies':>6s} {'mass PB':>9s} {'mass MJ':>9s} {'dm/m':>8s} "
         f"{'dI/I':>8s} {'FK com':>8s} {'FK rot':>8s} {'site xy':>8s} {'site z':>8s} "
         f"{'slide z':>8s} {'dep flr':>8s} {'dep self':>8s} {'pairs self/floor':>16s} "
         f"{'excl':>4s} {'z2s PB':>7s} {'z2s MJ':>7s} {'z MJX200':>8s}")
  print(hdr)
  for r in reports:
    zmjx = "skip" if r["z_mjx"] is None else f"{r['z_mjx'][0]:.3f}"
    print(f"{r['key']:12s} {r['nbody']:6d} {r['total_pb']:9.4f} {r['total_mj']:9.4f} "
          f"{r['mass_err']:8.1e} {r['inertia_err']:8.1e} {r['fk_pos']:8.1e} {r['fk_rot']:8.1e} "
          f"{r['site_xy']:8.1e} {r['site_z']:8.1e} {r['site_z_slide']:8.1e} "
          f"{r['depth_floor']:8.1e} {r['depth_self']:8.1e} "
          f"{str(r['pairs_self']) + '/' + str(r['pairs_floor']):>16s} {r['excludes']:4d} "
          f"{r['z_pb']:7.3f} {r['z_mj']:7.3f} {zmjx:>8s}")
  if failed:
    sys.exit(1)


if __name__ == "__main__":
  main()

"""Stage 1, assembly: one body per PyBullet link with mass, the massless dummy links' joints folded
into it, geometry from the source MJCF placed in PyBullet's link frames, the part sites."""
from __future__ import annotations

import numpy as np

from tools.build_assets.options import (
  BULLET_BREAKING_THRESHOLD,
  BULLET_CONVEX_MARGIN,
  FLOOR_LATERAL_FRICTION,
  BuildError,
  check,
)


def is_real(link):
  return link["mass"] > 0


def assemble(pb, src):
  links = pb["links"]
  real = [l for l in sorted(links) if is_real(links[l])]
  bodies = {}  # link index -> body dict
  for l in real:
    L = links[l]
    # walk up to the nearest real ancestor, collecting the joints of the dummy links
    chain = []
    cur = l
    while True:
      if cur == -1:
        parent_real = -1 if is_real(links[-1]) else None
        break
      par = links[cur]["parent"]
      if links[cur]["joint_type"] != 4:
        chain.append(cur)
      elif cur != l:
        raise BuildError(f"fixed joint inside a dummy chain at link {links[cur]['name']}")
      if par == -1 and not is_real(links[-1]):
        parent_real = None
        break
      if is_real(links[par]):
        parent_real = par
        break
      check(links[par]["mass"] == 0, "dummy with mass")
      cur = par
    chain.reverse()
    if l == -1:
      chain = []
      parent_real = None
    # make sure dummies carry no geometry in the source (they are not named there)
    check(L["name"] in src["bodies"], f"real link {L['name']} not a source body")
    free = (l == -1)
    if free:
      check(np.allclose(L["iorn"], [1, 0, 0, 0]), "base inertial frame rotated")
      pos = L["com_pos"].copy()
    elif chain:
      pos = links[chain[0]]["frame_pos"].copy()
    else:
      pos = L["com_pos"].copy()
    joints = []
    for c in chain:
      C = links[c]
      jt = C["joint_type"]
      check(jt in (0, 1), f"joint type {jt} not handled")
      axis = C["axis_world"] / np.linalg.norm(C["axis_world"])
      rng = None
      if C["lower"] <= C["upper"]:
        rng = (C["lower"], C["upper"])
      joints.append({"name": C["joint_name"], "type": "hinge" if jt == 0 else "slide",
                     "anchor": C["frame_pos"].copy(), "axis": axis, "range_pb": rng,
                     "dummy": c, "axis_norm": float(np.linalg.norm(C["axis_world"]))})
    bodies[l] = {"link": l, "name": L["name"], "parent": parent_real, "pos": pos,
                 "free": free, "joints": joints, "mass": L["mass"], "inertia": L["inertia"],
                 "com_pos": L["com_pos"], "com_R": L["com_R"],
                 "frame_pos": L["frame_pos"], "frame_R": L["frame_R"],
                 "src": src["bodies"][L["name"]], "children": [], "sites": []}
  for l, B in bodies.items():
    if B["parent"] is not None:
      bodies[B["parent"]]["children"].append(l)
  # source joint ranges (double precision) must agree with what PyBullet read
  for B in bodies.values():
    sj = {j["name"]: j for j in B["src"]["joints"]}
    for j in B["joints"]:
      check(j["name"] in sj, f"joint {j['name']} not in source body {B['name']}")
      s = sj[j["name"]]
      if j["range_pb"] is None:
        check(s["range"] is None, f"{j['name']}: source limited, PyBullet not")
        j["range"] = None
      else:
        check(s["range"] is not None, f"{j['name']}: PyBullet limited, source not")
        check(np.allclose(s["range"], j["range_pb"], atol=1e-6),
              f"{j['name']}: range {s['range']} vs PyBullet {j['range_pb']}")
        j["range"] = tuple(float(x) for x in s["range"])
      check(s["type"] == j["type"], f"{j['name']}: type {s['type']} vs {j['type']}")
    check(len(sj) == len(B["joints"]), f"{B['name']}: joint count differs from source")
  # part sites: real link -> its COM on its body; dummy link -> the child real body at the
  # joint anchor; floor -> worldbody
  dummy_owner = {j["dummy"]: l for l, B in bodies.items() for j in B["joints"]}
  world_sites = []
  for part in pb["parts"]:
    if part["floor"]:
      world_sites.append((part["name"], part["pos"]))
      continue
    l = part["link"]
    if l in bodies:
      B = bodies[l]
      B["sites"].append((part["name"], B["com_pos"] - B["pos"]))
    else:
      check(l in dummy_owner, f"part {part['name']} is neither real nor a joint dummy")
      B = bodies[dummy_owner[l]]
      B["sites"].append((part["name"], links[l]["com_pos"] - B["pos"]))
  return bodies, world_sites


def geom_world(B, g, coordinate):
  """World pose (pos, R) of source geom g of body B at the zero configuration."""
  # PyBullet places the geoms of a link in that link's frame; for coordinate="global" the
  # source body frames are the world origin, so the "local" numbers are the global ones.
  fR, fpos = B["frame_R"], B["frame_pos"]
  return fpos + fR @ g["pos"], fR @ g["mat"]


def flag_distance(B, coordinate):
  """Bullet's contact breaking threshold (m) of body B's link against the floor, from its geoms in
  the link's COM frame (options.BULLET_BREAKING_THRESHOLD): the originals' foot-flag distance."""
  lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
  for g in B["src"]["geoms"]:
    wpos, wR = geom_world(B, g, coordinate)
    c = B["com_R"].T @ (wpos - B["com_pos"])
    R = B["com_R"].T @ wR
    r = g["radius"]
    if g["type"] == "sphere":
      e = np.full(3, r)
    elif "fromto" in g:
      e = np.abs(R[:, 2]) * g["halflen"] + r + BULLET_CONVEX_MARGIN
    else:
      e = np.abs(R) @ np.array([r, r, r + g["halflen"]])
    lo, hi = np.minimum(lo, c - e), np.maximum(hi, c + e)
  center, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
  return BULLET_BREAKING_THRESHOLD * float(np.linalg.norm(center) + np.linalg.norm(half))


def floor_friction(bodies):
  return min(FLOOR_LATERAL_FRICTION * B_fric for B_fric in
             (g["friction"] for B in bodies.values() for g in B["src"]["geoms"]))

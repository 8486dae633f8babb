"""The source MJCF in pybullet_data/mjcf/: geometry, contype/conaffinity, joint ranges."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from tools.build_assets.options import check


def axisangle_mat(axis, angle):
  a = np.asarray(axis, float)
  a = a / np.linalg.norm(a)
  K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
  return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def z_to_vec_mat(v):
  """Rotation taking +z onto unit vector v (MuJoCo's convention for fromto capsules)."""
  v = np.asarray(v, float) / np.linalg.norm(v)
  z = np.array([0.0, 0.0, 1.0])
  c = float(np.dot(z, v))
  axis = np.cross(z, v)
  s = np.linalg.norm(axis)
  if s < 1e-12:
    return np.eye(3) if c > 0 else axisangle_mat([1, 0, 0], np.pi)
  return axisangle_mat(axis / s, np.arctan2(s, c))


def parse_source(path):
  root = ET.parse(path).getroot()
  comp = root.find("compiler")
  angle = comp.get("angle", "degree") if comp is not None else "degree"
  coord = comp.get("coordinate", "local") if comp is not None else "local"
  scale = np.pi / 180 if angle == "degree" else 1.0
  defaults = {"geom": {}, "joint": {}}
  dflt = root.find("default")
  if dflt is not None:
    check(dflt.find("default") is None, f"{path}: nested default classes not handled")
    for tag in defaults:
      e = dflt.find(tag)
      if e is not None:
        defaults[tag] = dict(e.attrib)
  bodies = {}

  def vec(s):
    return np.array([float(x) for x in s.split()])

  def walk(elem):
    name = elem.get("name")
    check(name is not None, f"{path}: unnamed body")
    geoms, joints = [], []
    for ge in elem.findall("geom"):
      a = dict(defaults["geom"])
      a.update(ge.attrib)
      gtype = a.get("type", "sphere")
      size = vec(a["size"])
      g = {"name": a.get("name"), "type": gtype,
           "contype": int(a.get("contype", 1)), "conaffinity": int(a.get("conaffinity", 1)),
           "condim": int(a.get("condim", 3)),
           "friction": vec(a.get("friction", "1 0.005 0.0001"))[0]}
      check(gtype in ("capsule", "sphere"), f"{path}: geom type {gtype} not handled")
      if "fromto" in a:
        ft = vec(a["fromto"])
        g["fromto"] = (ft[:3], ft[3:])
        g["radius"] = size[0]
        center = 0.5 * (ft[:3] + ft[3:])
        g["pos"] = center
        g["mat"] = z_to_vec_mat(ft[3:] - ft[:3])
        g["halflen"] = 0.5 * np.linalg.norm(ft[3:] - ft[:3])
      else:
        g["pos"] = vec(a.get("pos", "0 0 0"))
        g["radius"] = size[0]
        if gtype == "capsule":
          g["halflen"] = size[1]
        check(not any(k in a for k in ("quat", "euler", "xyaxes", "zaxis")),
              f"{path}: geom orientation spec not handled")
        if "axisangle" in a:
          aa = vec(a["axisangle"])
          g["mat"] = axisangle_mat(aa[:3], aa[3] * scale)
        else:
          g["mat"] = np.eye(3)
      geoms.append(g)
    for je in elem.findall("joint"):
      a = dict(defaults["joint"])
      a.update(je.attrib)
      limited = a.get("limited", "false") == "true"
      rng = vec(a["range"]) * scale if (limited and "range" in a) else None
      joints.append({"name": a["name"], "type": a.get("type", "hinge"), "range": rng})
    bodies[name] = {"geoms": geoms, "joints": joints}
    for be in elem.findall("body"):
      walk(be)

  for be in root.find("worldbody").findall("body"):
    walk(be)
  return {"coordinate": coord, "bodies": bodies}

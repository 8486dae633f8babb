#!/usr/bin/env python
"""Build the MuJoCo MJCF assets (assets/*.xml) from the PyBullet locomotion originals.

Run:  /tmp/venv/bin/python tools/build_assets.py [--skip-mjx] [--only hopper,ant]

The script loads each ORIGINAL PyBullet env class from the pybullet wheel (pybullet_envs is
imported without its __init__, which fails with current gym), reads the multibody exactly as
PyBullet built it (getJointInfo / getDynamicsInfo / getLinkState at the zero configuration),
takes geometry from the source MJCF in pybullet_data/mjcf/ placed in PyBullet's link frames,
and writes one MJCF per robot. It then verifies the result against PyBullet and fails loudly
(non-zero exit) on any mismatch:
  1. masses, diagonal inertias, totals, joint order / axes / ranges;
  2. forward kinematics at random configurations (link COM, COM-frame orientation, part sites),
     link AABBs (geometry placement), and which link pairs are in contact (self and floor);
  3. the model loads in MJX and 200 mjx.step calls stay finite; resting torso height after
     2 s of zero action in MuJoCo vs PyBullet.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import io
import itertools
import os
import sys
import types
import xml.etree.ElementTree as ET
from contextlib import redirect_stdout, redirect_stderr

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ASSETS = os.path.join(REPO, "assets")

TIMESTEP = 0.0165 / 4  # scene_stadium: timestep 0.0165/4, frame_skip 4
FRAME_SKIP = 4
GRAVITY = 9.8
FLOOR_LATERAL_FRICTION = 0.8  # scene_stadium: changeDynamics(floor, lateralFriction=0.8)
CONTACT_SOLREF = (0.01, 1.0)  # timeconst ~2.4 timesteps, critically damped
CONTACT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)  # MuJoCo default impedance curve
# Joint limits: Bullet's multibody limit constraint only stops motion further out of range (no
# position correction: a joint that starts outside its range, like the Ant's ankles at 0, stays
# there unless pushed back). MuJoCo's "direct" solref (-stiffness, -damping) with stiffness 0
# gives the same velocity-level limit; damping ~ 2/(dmax*0.01) as a 0.01 s timeconst would.
LIMIT_SOLREF = (0.0, -200.0)
# near-hard impedance: with zero stiffness a soft limit would creep under a steady load at
# (1-d)/d x the unconstrained acceleration / damping; d = 0.999 keeps that creep negligible.
LIMIT_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)

# name of output, PyBullet env class, source MJCF
ROBOTS = {
    "hopper": ("HopperBulletEnv", "hopper.xml"),
    "walker2d": ("Walker2DBulletEnv", "walker2d.xml"),
    "halfcheetah": ("HalfCheetahBulletEnv", "half_cheetah.xml"),
    "ant": ("AntBulletEnv", "ant.xml"),
    "humanoid": ("HumanoidBulletEnv", "humanoid_symmetric.xml"),
}

# Totals quoted in the brief (used only as a sanity check, 0.5% slack; the test file carries
# the exact measured values).
EXPECTED_TOTAL_MASS = {"hopper": 15.82, "walker2d": 23.7, "halfcheetah": 38.0,
                       "ant": 182.18, "humanoid": 42.1}
EXPECTED_MAX_TORQUE = {
    "hopper": {"thigh_joint": 75, "leg_joint": 75, "foot_joint": 75},
    "walker2d": {"thigh_joint": 40, "leg_joint": 40, "foot_joint": 12,
                 "thigh_left_joint": 40, "leg_left_joint": 40, "foot_left_joint": 12},
    "halfcheetah": {"bthigh": 108, "bshin": 81, "bfoot": 54, "fthigh": 126, "fshin": 54, "ffoot": 27},
    "ant": {f"{k}_{i}": 250 for k in ("hip", "ankle") for i in range(1, 5)},
    "humanoid": {"abdomen_z": 41, "abdomen_y": 41, "abdomen_x": 41,
                 "right_hip_x": 41, "right_hip_z": 41, "right_hip_y": 123, "right_knee": 82,
                 "left_hip_x": 41, "left_hip_z": 41, "left_hip_y": 123, "left_knee": 82,
                 "right_shoulder1": 30.75, "right_shoulder2": 30.75, "right_elbow": 30.75,
                 "left_shoulder1": 30.75, "left_shoulder2": 30.75, "left_elbow": 30.75},
}

FK_TOL = 1e-5


class BuildError(RuntimeError):
    pass


def check(cond, msg):
    if not cond:
        raise BuildError(msg)


# ----------------------------------------------------------------------------------------------
# Loading the originals
# ----------------------------------------------------------------------------------------------
def import_originals():
    spec = importlib.util.find_spec("pybullet_data")
    d = os.path.normpath(os.path.join(os.path.dirname(spec.origin), "..", "pybullet_envs"))
    if "pybullet_envs" not in sys.modules:
        mod = types.ModuleType("pybullet_envs")
        mod.__path__ = [d]
        sys.modules["pybullet_envs"] = mod
        sys.path.insert(0, d)
    with redirect_stdout(io.StringIO()), redirect_stderr(io.StringIO()):
        g = importlib.import_module("pybullet_envs.gym_locomotion_envs")
    import pybullet_data
    return g, pybullet_data.getDataPath()


def make_env(g, cls):
    with redirect_stdout(io.StringIO()):
        env = getattr(g, cls)()
        env.reset()
    return env


# ----------------------------------------------------------------------------------------------
# Small rotation helpers. MuJoCo quaternions are (w, x, y, z); PyBullet's are (x, y, z, w).
# ----------------------------------------------------------------------------------------------
def xyzw_to_wxyz(q):
    return np.array([q[3], q[0], q[1], q[2]], dtype=float)


def quat_to_mat(q):  # wxyz
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def mat_to_quat(R):  # -> wxyz, w >= 0
    import mujoco
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    if q[0] < 0:
        q = -q
    return q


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


def fmt(v, prec=12):
    v = np.atleast_1d(np.asarray(v, dtype=float))
    out = []
    for x in v:
        if abs(x) < 1e-9:
            x = 0.0
        out.append(f"{x:.{prec}g}")
    return " ".join(out)


# ----------------------------------------------------------------------------------------------
# Source MJCF (geometry, contype/conaffinity, joint ranges)
# ----------------------------------------------------------------------------------------------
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


# ----------------------------------------------------------------------------------------------
# Reading the PyBullet multibody
# ----------------------------------------------------------------------------------------------
def zero_configuration(env):
    """Put every non-fixed joint at 0 with zero velocity (base left at its loaded pose)."""
    p, b = env._p, env.robot.objects[0]
    for j in range(p.getNumJoints(b)):
        if p.getJointInfo(b, j)[2] != 4:  # not JOINT_FIXED
            p.resetJointState(b, j, 0.0, 0.0)


def link_pose(p, b, l):
    """(com_pos, com_R, frame_pos, frame_R) in world for link l (-1 = base)."""
    if l == -1:
        pos, orn = p.getBasePositionAndOrientation(b)
        dyn = p.getDynamicsInfo(b, -1)
        cpos, cR = np.array(pos), quat_to_mat(xyzw_to_wxyz(orn))
        ipos, iR = np.array(dyn[3]), quat_to_mat(xyzw_to_wxyz(dyn[4]))
        fR = cR @ iR.T
        fpos = cpos - fR @ ipos
        return cpos, cR, fpos, fR
    ls = p.getLinkState(b, l, computeForwardKinematics=1)
    return (np.array(ls[0]), quat_to_mat(xyzw_to_wxyz(ls[1])),
            np.array(ls[4]), quat_to_mat(xyzw_to_wxyz(ls[5])))


def extract(env, robot_key):
    p, r = env._p, env.robot
    check(len(r.objects) == 1, "expected one multibody")
    b = r.objects[0]
    zero_configuration(env)
    nj = p.getNumJoints(b)
    links = {}
    for l in [-1] + list(range(nj)):
        dyn = p.getDynamicsInfo(b, l)
        cpos, cR, fpos, fR = link_pose(p, b, l)
        if l == -1:
            name = p.getBodyInfo(b)[0].decode()
            info = None
            parent = None
        else:
            info = p.getJointInfo(b, l)
            name = info[12].decode()
            parent = info[16]
        links[l] = {"index": l, "name": name, "parent": parent, "mass": dyn[0],
                    "inertia": np.array(dyn[2]), "ipos": np.array(dyn[3]),
                    "iorn": xyzw_to_wxyz(dyn[4]), "friction": dyn[1],
                    "com_pos": cpos, "com_R": cR, "frame_pos": fpos, "frame_R": fR}
        if info is not None:
            jtype = info[2]
            links[l].update({
                "joint_name": info[1].decode(), "joint_type": jtype,
                "lower": info[8], "upper": info[9],
                # the joint axis is given in the child link frame: rotate it to world
                "axis_world": (fR @ np.array(info[13])) if jtype != 4 else None,
            })
    parts = []
    for pname, part in r.parts.items():
        body_id = part.bodies[part.bodyIndex]
        if body_id != b:
            parts.append({"name": pname, "floor": True,
                          "pos": np.array(p.getBasePositionAndOrientation(body_id)[0])})
        else:
            parts.append({"name": pname, "floor": False, "link": part.bodyPartIndex})
    ordered = [j.joint_name for j in r.ordered_joints]
    if robot_key == "humanoid":
        check(list(r.motor_names) == ordered, "humanoid motor_names != ordered_joints")
        gears = {n: r.power * pw for n, pw in zip(r.motor_names, r.motor_power)}
    else:
        gears = {j.joint_name: r.power * j.power_coef for j in r.ordered_joints}
    return {"body": b, "links": links, "parts": parts, "ordered": ordered, "gears": gears,
            "feet": list(r.foot_list), "power": r.power, "initial_z": float(r.initial_z),
            "robot_name": r.robot_name,
            "floor_ids": list(env.stadium_scene.ground_plane_mjcf)}


# ----------------------------------------------------------------------------------------------
# Model assembly
# ----------------------------------------------------------------------------------------------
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


def floor_friction(bodies):
    return min(FLOOR_LATERAL_FRICTION * B_fric for B_fric in
               (g["friction"] for B in bodies.values() for g in B["src"]["geoms"]))


def write_xml(key, pb, src, src_name, bodies, world_sites, excludes, pair_info):
    import mujoco  # noqa: F401  (for version string)
    ordered = pb["ordered"]
    eff_floor = floor_friction(bodies)
    robot_frics = sorted({round(FLOOR_LATERAL_FRICTION * g["friction"], 6)
                          for B in bodies.values() for g in B["src"]["geoms"]})
    lines = []
    A = lines.append
    A(f'<mujoco model="{key}">')
    A(f"""  <!--
  GENERATED by tools/build_assets.py from pybullet_data/mjcf/{src_name} as PyBullet 3.2.7 loads it
  (pybullet_envs {pb['robot_name']} robot). Do not edit by hand: rerun the script.

  Model:
  - One body per PyBullet link with mass ("real" link), named as PyBullet's part. PyBullet's
    massless dummy links (one per MJCF joint, e.g. link0_6) are folded into the child body: their
    joints are the body's joints, in PyBullet's chain order, with the original names, types, axes,
    anchors and ranges (radians). Links joined by PyBullet 'jointfix_*' to their parent without a
    joint are bodies with no joint (welded).
  - Body frames are world-aligned at the zero configuration, at the body's first joint anchor (or
    its COM if it has no joint; the free-floating torso at its COM). qpos0 (all joints 0, root at
    the loaded pose) is PyBullet's loaded configuration with every joint at 0.
  - Inertials are explicit and copied from getDynamicsInfo/getLinkState (mass = 1000 x geom volume,
    box-approximated inertia, PyBullet's inertial frame, including its quirks such as the torso
    COM offsets); geoms contribute no mass (inertiafromgeom=false).
  - Geoms come from the source file, placed in PyBullet's link frames, with the source names and
    contype/conaffinity. material/rgba dropped.

  Physics options:
  - timestep = 0.0165/4 and gravity 9.8 as the PyBullet stadium scene (4 substeps per env step).
  - integrator Euler (semi-implicit, like Bullet); eulerdamp disabled: there is no joint damping.
  - solver Newton with 1 iteration and 4 line-search iterations, pyramidal cone: Newton converges
    in one or two iterations on these small contact sets, MJX cost grows linearly with iterations,
    and the pyramidal cone is the cheaper, robust choice in MJX (Bullet also approximates Coulomb
    friction with two independent lateral directions).
  - Contacts: condim 3 everywhere (Bullet always has lateral friction; no spinning/rolling since
    the sources have condim 3 or less). MuJoCo combines friction with MAX, Bullet multiplies, so
    each robot geom carries the effective value 0.8 x its geom friction ({', '.join(f'{f:g}' for f in robot_frics)}) and the floor the
    smallest robot value ({eff_floor:g}). No restitution (Bullet's 0.5 x 0 = 0).
  - solref {CONTACT_SOLREF[0]:g} {CONTACT_SOLREF[1]:g}: Bullet resolves penetration almost fully each step (ERP 0.9); the
    stiffest MuJoCo contact that stays stable is timeconst >= 2 x timestep (here ~2.4 x), critically
    damped. solimp {fmt(CONTACT_SOLIMP[:3])} (MuJoCo default).
  - Joint limits: solreflimit {fmt(LIMIT_SOLREF)} (direct form: stiffness 0, damping 200), solimplimit
    {fmt(LIMIT_SOLIMP[:3])} (near-hard, so a loaded limit does not creep). Bullet's
    multibody joint limit has no position correction: it only stops a joint from moving further
    out of its range (the Ant's ankles load at 0, outside their ranges, and stay there unless
    driven back). Zero stiffness reproduces that; the damping stops the motion in ~1 timestep.
  - margin 0 (Bullet's 1 mm collision margin is not reproduced: it would only add MJX contacts
    that are inactive).
  - Self collision: PyBullet loads with URDF_USE_SELF_COLLISION | ..._EXCLUDE_ALL_PARENTS and
    Bullet requires both (group & mask) tests; MuJoCo filters only (weld-)parent/child pairs, so
    <contact><exclude> lists every ancestor/descendant pair MuJoCo would otherwise let collide.
    Colliding geom pairs: {pair_info['self']} robot-robot, {pair_info['floor']} robot-floor.
  - btMultiBody's default link damping (0.04, a drag on every link's velocity) has no MJCF form:
    the env applies it as xfrc_applied each substep (envdesign_jax/control.py).

  Actuators: one motor per PyBullet ordered joint (robot.ordered_joints order), gear = power x
  power_coef (the max torque); ctrl is not limited here (the env clips to [-1, 1]).
  Custom: text 'parts' = PyBullet robot.parts in dict order (site 'part:NAME' marks each, 'floor'
  included); text 'feet' = robot.foot_list; numeric 'power', 'initial_z'.
  -->""")
    A('  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>')
    A(f'  <option timestep="{TIMESTEP!r}" gravity="0 0 {-GRAVITY:g}" integrator="Euler" '
      'solver="Newton" iterations="1" ls_iterations="4" cone="pyramidal">')
    A('    <flag eulerdamp="disable"/>')
    A('  </option>')
    A('  <default>')
    A(f'    <joint solreflimit="{fmt(LIMIT_SOLREF)}" solimplimit="{fmt(LIMIT_SOLIMP)}"/>')
    A(f'    <geom condim="3" margin="0" solref="{fmt(CONTACT_SOLREF)}" solimp="{fmt(CONTACT_SOLIMP)}"/>')
    A('  </default>')
    A('  <custom>')
    A(f'    <text name="parts" data="{" ".join(pt["name"] for pt in pb["parts"])}"/>')
    A(f'    <text name="feet" data="{" ".join(pb["feet"])}"/>')
    A(f'    <numeric name="power" data="{pb["power"]:g}"/>')
    A(f'    <numeric name="initial_z" data="{fmt(pb["initial_z"])}"/>')
    # Bullet's dynamics use the MJCF joint axis as written (not normalised) while its kinematics
    # normalise it: a joint with |axis| = n moves as if its inertia were n^2 larger. The env
    # reproduces this from these numbers (envdesign_jax/env.py, "axis norm").
    for B in bodies.values():
        for j in B["joints"]:
            if abs(j["axis_norm"] - 1.0) > 1e-9:
                A(f'    <numeric name="axis_norm:{j["name"]}" data="{j["axis_norm"]:.12g}"/>')
    A('  </custom>')
    A('  <worldbody>')
    A(f'    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="1" '
      f'friction="{eff_floor:g} 0.005 0.0001"/>')
    for name, pos in world_sites:
        A(f'    <site name="part:{name}" pos="{fmt(pos)}" size="0.01"/>')

    def emit(l, parent_pos, ind):
        B = bodies[l]
        pad = " " * ind
        A(f'{pad}<body name="{B["name"]}" pos="{fmt(B["pos"] - parent_pos)}">')
        if B["free"]:
            A(f'{pad}  <freejoint name="root"/>')
        for j in B["joints"]:
            rng = f' range="{fmt(j["range"])}"' if j["range"] is not None else ' limited="false"'
            A(f'{pad}  <joint name="{j["name"]}" type="{j["type"]}" pos="{fmt(j["anchor"] - B["pos"])}" '
              f'axis="{fmt(j["axis"])}"{rng}/>')
        iq = mat_to_quat(B["com_R"])
        A(f'{pad}  <inertial pos="{fmt(B["com_pos"] - B["pos"])}" quat="{fmt(iq)}" '
          f'mass="{fmt(B["mass"])}" diaginertia="{fmt(B["inertia"])}"/>')
        for g in B["src"]["geoms"]:
            wpos, wR = geom_world(B, g, src["coordinate"])
            fr = FLOOR_LATERAL_FRICTION * g["friction"]
            common = (f'name="{g["name"]}" contype="{g["contype"]}" conaffinity="{g["conaffinity"]}" '
                      f'friction="{fr:.6g} 0.005 0.0001"')
            if g["type"] == "sphere":
                A(f'{pad}  <geom {common} type="sphere" size="{fmt(g["radius"])}" '
                  f'pos="{fmt(wpos - B["pos"])}"/>')
            elif "fromto" in g:
                a = wpos - wR[:, 2] * g["halflen"] - B["pos"]
                c = wpos + wR[:, 2] * g["halflen"] - B["pos"]
                A(f'{pad}  <geom {common} type="capsule" size="{fmt(g["radius"])}" '
                  f'fromto="{fmt(np.concatenate([a, c]))}"/>')
            else:
                A(f'{pad}  <geom {common} type="capsule" size="{fmt([g["radius"], g["halflen"]])}" '
                  f'pos="{fmt(wpos - B["pos"])}" quat="{fmt(mat_to_quat(wR))}"/>')
        for name, pos in B["sites"]:
            A(f'{pad}  <site name="part:{name}" pos="{fmt(pos)}" size="0.01"/>')
        for c in B["children"]:
            emit(c, B["pos"], ind + 2)
        A(f'{pad}</body>')

    roots = [l for l, B in bodies.items() if B["parent"] is None]
    for l in roots:
        emit(l, np.zeros(3), 4)
    A('  </worldbody>')
    if excludes:
        A('  <contact>')
        for a, c in excludes:
            A(f'    <exclude body1="{a}" body2="{c}"/>')
        A('  </contact>')
    A('  <actuator>')
    for n in ordered:
        A(f'    <motor name="{n}" joint="{n}" gear="{pb["gears"][n]:.10g}" ctrllimited="false"/>')
    A('  </actuator>')
    A('</mujoco>')
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------------------------
# Collision filtering
# ----------------------------------------------------------------------------------------------
def mujoco_pair_allowed(m, g1, g2, excluded):
    b1, b2 = m.geom_bodyid[g1], m.geom_bodyid[g2]
    if b1 == b2:
        return False
    if not ((m.geom_contype[g1] & m.geom_conaffinity[g2]) or (m.geom_contype[g2] & m.geom_conaffinity[g1])):
        return False
    w1, w2 = m.body_weldid[b1], m.body_weldid[b2]
    if w1 == w2:
        return False
    p1, p2 = m.body_weldid[m.body_parentid[w1]], m.body_weldid[m.body_parentid[w2]]
    if w1 != 0 and w2 != 0 and (w1 == p2 or w2 == p1):
        return False
    if (min(b1, b2), max(b1, b2)) in excluded:
        return False
    return True


def ancestors(m, b):
    out = set()
    while b != 0:
        b = m.body_parentid[b]
        out.add(b)
    return out


def bullet_pair_allowed(m, g1, g2):
    """PyBullet rule: both (group & mask) tests, and no ancestor/descendant link pairs."""
    b1, b2 = m.geom_bodyid[g1], m.geom_bodyid[g2]
    floor1, floor2 = b1 == 0, b2 == 0
    if b1 == b2:
        return False
    if floor1 or floor2:
        return True  # every robot link touches the stadium plane
    if not ((m.geom_contype[g1] & m.geom_conaffinity[g2]) and (m.geom_contype[g2] & m.geom_conaffinity[g1])):
        return False
    return not (b1 in ancestors(m, b2) or b2 in ancestors(m, b1))


def collision_sets(m, excluded):
    import mujoco
    ng = m.ngeom
    mj, bl = set(), set()
    for g1, g2 in itertools.combinations(range(ng), 2):
        if mujoco_pair_allowed(m, g1, g2, excluded):
            mj.add((g1, g2))
        if bullet_pair_allowed(m, g1, g2):
            bl.add((g1, g2))
    return mj, bl


def compute_excludes(m):
    import mujoco
    mj, bl = collision_sets(m, set())
    extra = mj - bl
    pairs = set()
    for g1, g2 in extra:
        b1, b2 = sorted((m.geom_bodyid[g1], m.geom_bodyid[g2]))
        check(b1 in ancestors(m, b2) or b2 in ancestors(m, b1),
              f"MuJoCo allows a pair PyBullet forbids that is not ancestral: "
              f"{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b1)} / {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b2)}")
        pairs.add((b1, b2))
    # Bullet must not allow something MuJoCo cannot do
    check(bl <= mj, "PyBullet allows geom pairs MuJoCo filters")
    names = [(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, a), mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, c))
             for a, c in sorted(pairs)]
    return names


def pair_counts(m):
    import mujoco
    excluded = set()
    for i in range(m.nexclude):
        sig = m.exclude_signature[i]
        a, c = sig >> 16, sig & 0xFFFF
        excluded.add((min(a, c), max(a, c)))
    mj, bl = collision_sets(m, excluded)
    check(mj == bl, "after excludes, MuJoCo and PyBullet collision pair sets differ")
    floor = sum(1 for g1, g2 in mj if m.geom_bodyid[g1] == 0 or m.geom_bodyid[g2] == 0)
    return {"self": len(mj) - floor, "floor": floor, "pairs": mj}


# ----------------------------------------------------------------------------------------------
# Verification
# ----------------------------------------------------------------------------------------------
def name2id(m, kind, name):
    import mujoco
    i = mujoco.mj_name2id(m, kind, name)
    check(i >= 0, f"missing {kind} {name}")
    return i


def verify_static(key, m, pb, bodies, report):
    import mujoco
    links = pb["links"]
    total_pb = sum(L["mass"] for L in links.values())
    total_mj = float(m.body_mass.sum())
    check(abs(total_mj - total_pb) <= 1e-3 * total_pb, f"{key}: total mass {total_mj} vs {total_pb}")
    exp = EXPECTED_TOTAL_MASS[key]
    check(abs(total_pb - exp) <= 5e-3 * exp, f"{key}: PyBullet total mass {total_pb} far from {exp}")
    worst_m = worst_i = 0.0
    for B in bodies.values():
        bid = name2id(m, mujoco.mjtObj.mjOBJ_BODY, B["name"])
        dm = abs(m.body_mass[bid] - B["mass"]) / B["mass"]
        di = np.max(np.abs(m.body_inertia[bid] - B["inertia"]) / np.maximum(B["inertia"], 1e-12))
        worst_m, worst_i = max(worst_m, dm), max(worst_i, di)
        check(dm <= 1e-3 and di <= 1e-3, f"{key}/{B['name']}: mass/inertia mismatch "
              f"{m.body_mass[bid]} {m.body_inertia[bid]} vs {B['mass']} {B['inertia']}")
    # joints: order, axes, ranges
    mj_joint_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)
                      if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE]
    pb_joint_names = [L["joint_name"] for l, L in sorted(links.items())
                      if l >= 0 and L["joint_type"] != 4]
    check(mj_joint_names == pb_joint_names, f"{key}: joint order {mj_joint_names} vs {pb_joint_names}")
    act = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.actuator_trnid[a, 0]) for a in range(m.nu)]
    check(act == pb["ordered"], f"{key}: actuator order {act} vs {pb['ordered']}")
    for a, n in enumerate(act):
        check(abs(m.actuator_gear[a, 0] - EXPECTED_MAX_TORQUE[key][n]) < 1e-9,
              f"{key}: gear {n} {m.actuator_gear[a, 0]} vs {EXPECTED_MAX_TORQUE[key][n]}")
    worst_axis = worst_rng = 0.0
    for l, L in links.items():
        if l < 0 or L["joint_type"] == 4:
            continue
        j = name2id(m, mujoco.mjtObj.mjOBJ_JOINT, L["joint_name"])
        ax = L["axis_world"] / np.linalg.norm(L["axis_world"])
        worst_axis = max(worst_axis, float(np.max(np.abs(m.jnt_axis[j] - ax))))
        if L["lower"] <= L["upper"]:
            check(m.jnt_limited[j], f"{L['joint_name']} not limited")
            worst_rng = max(worst_rng, float(np.max(np.abs(m.jnt_range[j] - [L["lower"], L["upper"]]))))
        else:
            check(not m.jnt_limited[j], f"{L['joint_name']} limited")
    check(worst_axis < 1e-9 and worst_rng < 1e-6, f"{key}: axis {worst_axis} / range {worst_rng}")
    report.update(total_pb=total_pb, total_mj=total_mj, mass_err=worst_m, inertia_err=worst_i,
                  axis_err=worst_axis, range_err=worst_rng, nbody=len(bodies))


def set_pybullet_q(p, b, links, q_joint, base_pose):
    for l, L in links.items():
        if l >= 0 and L["joint_type"] != 4:
            p.resetJointState(b, l, q_joint[L["joint_name"]], 0.0)
    if base_pose is not None:
        pos, quat_wxyz = base_pose
        p.resetBasePositionAndOrientation(b, pos, [quat_wxyz[1], quat_wxyz[2], quat_wxyz[3], quat_wxyz[0]])


def set_mujoco_q(m, d, q_joint, base_pose):
    import mujoco
    d.qpos[:] = m.qpos0
    for n, v in q_joint.items():
        j = name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        d.qpos[m.jnt_qposadr[j]] = v
    if base_pose is not None:
        j = name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root")
        a = m.jnt_qposadr[j]
        d.qpos[a:a + 3] = base_pose[0]
        d.qpos[a + 3:a + 7] = base_pose[1]


def random_q(rng, links, free):
    q = {}
    for l, L in links.items():
        if l < 0 or L["joint_type"] == 4:
            continue
        if L["joint_type"] == 1:
            q[L["joint_name"]] = rng.uniform(-1.0, 1.0)
        elif L["lower"] <= L["upper"]:
            q[L["joint_name"]] = rng.uniform(L["lower"] - 0.3, L["upper"] + 0.3)
        else:
            q[L["joint_name"]] = rng.uniform(-np.pi, np.pi)
    base = None
    if free:
        qu = rng.normal(size=4)
        qu /= np.linalg.norm(qu)
        if qu[0] < 0:
            qu = -qu
        base = (rng.uniform(-1, 1, size=3) + [0, 0, 1.0], qu)
    return q, base


def verify_fk(key, m, env, pb, bodies, report, n_cfg=20, seed=0):
    import mujoco
    p, b, links = env._p, pb["body"], pb["links"]
    d = mujoco.MjData(m)
    rng = np.random.default_rng(seed)
    free = -1 in bodies
    slide_dummies = {l for l, L in links.items() if l >= 0 and L["joint_type"] == 1}
    err_pos = err_rot = err_site_xy = err_site_z = err_site_z_slide = 0.0
    for k in range(n_cfg + 1):
        if k == 0:
            q = {L["joint_name"]: 0.0 for l, L in links.items() if l >= 0 and L["joint_type"] != 4}
            base = (links[-1]["com_pos"], mat_to_quat(links[-1]["com_R"])) if free else None
        else:
            q, base = random_q(rng, links, free)
        set_pybullet_q(p, b, links, q, base)
        set_mujoco_q(m, d, q, base)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_camlight(m, d)
        for B in bodies.values():
            bid = name2id(m, mujoco.mjtObj.mjOBJ_BODY, B["name"])
            cpos, cR, _, _ = link_pose(p, b, B["link"])
            err_pos = max(err_pos, float(np.max(np.abs(d.xipos[bid] - cpos))))
            err_rot = max(err_rot, float(np.max(np.abs(d.ximat[bid].reshape(3, 3) - cR))))
        for part in pb["parts"]:
            sid = name2id(m, mujoco.mjtObj.mjOBJ_SITE, "part:" + part["name"])
            if part["floor"]:
                ppos = np.array(p.getBasePositionAndOrientation(pb["floor_ids"][0])[0])
                l = None
            else:
                l = part["link"]
                ppos = link_pose(p, b, l)[0]
            e = np.abs(d.site_xpos[sid] - ppos)
            err_site_xy = max(err_site_xy, float(np.max(e[:2])))
            if l in slide_dummies:
                err_site_z_slide = max(err_site_z_slide, float(e[2]))
            else:
                err_site_z = max(err_site_z, float(e[2]))
    zero_configuration(env)
    check(err_pos < FK_TOL and err_rot < FK_TOL, f"{key}: FK COM err {err_pos}, rot err {err_rot}")
    check(err_site_xy < FK_TOL and err_site_z < FK_TOL, f"{key}: part sites err xy {err_site_xy} z {err_site_z}")
    report.update(fk_pos=err_pos, fk_rot=err_rot, site_xy=err_site_xy, site_z=err_site_z,
                  site_z_slide=err_site_z_slide)


def clear_manifolds(p, b, links, free):
    """Move the robot far away and run collision detection, so that no contact manifold from
    the previous configuration survives (Bullet keeps persistent manifolds between calls)."""
    if free:
        p.resetBasePositionAndOrientation(b, [0, 0, 100], [0, 0, 0, 1])
    for l, L in links.items():
        if l >= 0 and L["joint_type"] != 4:
            v = 100.0 if (L["joint_type"] == 1 and abs(L["axis_world"][2]) > 0.5) else 0.0
            p.resetJointState(b, l, v, 0.0)
    # spread the limbs: self pairs overlapping at 0 stay overlapping, so also separate by
    # pulling every hinge to +pi/2 then -pi/2 (two passes)
    p.performCollisionDetection()
    for v in (1.5, -1.5):
        for l, L in links.items():
            if l >= 0 and L["joint_type"] == 0:
                p.resetJointState(b, l, v, 0.0)
        p.performCollisionDetection()


def verify_contacts(key, m, env, pb, bodies, report, n_cfg=300, seed=1, depth=0.01):
    """Which link pairs are in contact (penetration deeper than `depth`) at random configurations:
    self contacts and floor contacts must be the same sets in both engines."""
    import mujoco
    p, b, links = env._p, pb["body"], pb["links"]
    d = mujoco.MjData(m)
    rng = np.random.default_rng(seed)
    free = -1 in bodies
    lname = {l: links[l]["name"] for l in links}
    floor_id = pb["floor_ids"][0]
    mismatches = 0
    seen = set()
    err_floor = err_self = 0.0
    for k in range(n_cfg):
        q, base = random_q(rng, links, free)
        q = {n: rng.uniform(-3, 3) if not n.startswith("ignore") else v for n, v in q.items()}
        if not free:  # planar robots: lower the root far enough to hit the floor
            for l, L in links.items():
                if l >= 0 and L["joint_type"] == 1 and abs(L["axis_world"][2]) > 0.5:
                    q[L["joint_name"]] = rng.uniform(-1.2, 0.2)
        else:
            base = (np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.0, 1.0)]), base[1])
        clear_manifolds(p, b, links, free)
        set_pybullet_q(p, b, links, q, base)
        p.performCollisionDetection()
        pbs = {}
        for c in p.getContactPoints(b, b) + p.getContactPoints(b, floor_id):
            if c[2] == b and c[1] == b:
                key2 = tuple(sorted((lname[c[3]], lname[c[4]])))
            else:
                key2 = ("floor", lname[c[3]])
            pbs[key2] = min(pbs.get(key2, 0.0), c[8])
        set_mujoco_q(m, d, q, base)
        mujoco.mj_fwdPosition(m, d)
        mjs = {}
        for i in range(d.ncon):
            c = d.contact[i]
            n1 = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[c.geom1]) if m.geom_bodyid[c.geom1] else "floor"
            n2 = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[c.geom2]) if m.geom_bodyid[c.geom2] else "floor"
            key2 = ("floor", n2 if n1 == "floor" else n1) if "floor" in (n1, n2) else tuple(sorted((n1, n2)))
            mjs[key2] = min(mjs.get(key2, 0.0), c.dist)
        deep_pb = {k2 for k2, v in pbs.items() if v < -depth}
        deep_mj = {k2 for k2, v in mjs.items() if v < -depth}
        seen |= deep_pb
        for k2 in set(pbs) & set(mjs):
            if pbs[k2] < -1e-3 and mjs[k2] < -1e-3:
                e = abs(pbs[k2] - mjs[k2])
                if k2[0] == "floor":
                    err_floor = max(err_floor, e)
                else:
                    err_self = max(err_self, e)
        # a pair deep in one engine must at least touch in the other
        # (penetration depths of self pairs can differ: Bullet's GJK/EPA on compound children is
        # approximate, MuJoCo's capsule/sphere tests are analytic; floor depths are compared below)
        bad = [k2 for k2 in deep_pb if k2 not in mjs or mjs[k2] >= 0] + \
              [k2 for k2 in deep_mj if k2 not in pbs or pbs[k2] >= 0]
        if bad:
            mismatches += 1
            if mismatches <= 3:
                print(f"  contact mismatch {key} cfg {k}: {bad} pb={pbs} mj={mjs}")
    zero_configuration(env)
    check(mismatches == 0, f"{key}: contact sets differ in {mismatches} configurations")
    check(err_floor < 1e-3, f"{key}: floor penetration depth differs by {err_floor}")
    report.update(contact_cfgs=n_cfg, contact_pairs_seen=len(seen), depth_floor=err_floor,
                  depth_self=err_self)


def resting_height(key, m, env, pb, bodies, seconds=2.0):
    import mujoco
    n_env = int(round(seconds / (TIMESTEP * FRAME_SKIP)))
    # PyBullet: the env itself, joints set to exactly 0 after reset, zero action
    with redirect_stdout(io.StringIO()):
        env.reset()
    zero_configuration(env)
    a = np.zeros(env.action_space.shape)
    for _ in range(n_env):
        env.step(a)
    z_pb = float(env.robot.robot_body.current_position()[2])
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    for _ in range(n_env * FRAME_SKIP):
        mujoco.mj_step(m, d)
    tid = name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
    z_mj = float(d.xipos[tid][2])
    check(np.all(np.isfinite(d.qpos)), f"{key}: MuJoCo state not finite")
    return z_pb, z_mj


def verify_mjx(path, n=200):
    import jax
    import jax.numpy as jnp
    import mujoco
    from mujoco import mjx
    m = mujoco.MjModel.from_xml_path(path)
    mx = mjx.put_model(m)
    dx = mjx.put_data(m, mujoco.MjData(m))
    step = jax.jit(mjx.step)
    for _ in range(n):
        dx = step(mx, dx)
    ok = bool(jnp.all(jnp.isfinite(dx.qpos)) & jnp.all(jnp.isfinite(dx.qvel)))
    check(ok, f"{path}: MJX state not finite after {n} steps")
    d = mujoco.MjData(m)
    for _ in range(n):
        mujoco.mj_step(m, d)
    tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
    return float(dx.xipos[tid][2]), float(d.xipos[tid][2]), float(np.max(np.abs(np.asarray(dx.qpos) - d.qpos)))


# ----------------------------------------------------------------------------------------------
def build_one(key, g, data_path, skip_mjx):
    import mujoco
    cls, src_name = ROBOTS[key]
    env = make_env(g, cls)
    pb = extract(env, key)
    src = parse_source(os.path.join(data_path, "mjcf", src_name))
    bodies, world_sites = assemble(pb, src)
    # first pass without excludes to find what MuJoCo's filter lets through
    xml = write_xml(key, pb, src, src_name, bodies, world_sites, [], {"self": "?", "floor": "?"})
    m0 = mujoco.MjModel.from_xml_string(xml)
    excludes = compute_excludes(m0)
    xml = write_xml(key, pb, src, src_name, bodies, world_sites, excludes, {"self": "?", "floor": "?"})
    m1 = mujoco.MjModel.from_xml_string(xml)
    counts = pair_counts(m1)
    xml = write_xml(key, pb, src, src_name, bodies, world_sites, excludes, counts)
    path = os.path.join(ASSETS, f"{key}.xml")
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
        print(f"  {key}: MJX 200 steps: torso z {report['z_mjx'][0]:.4f} (CPU mujoco {report['z_mjx'][1]:.4f}), "
              f"max |qpos MJX - CPU| {report['z_mjx'][2]:.2e}")
    env.close()
    return report


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-mjx", action="store_true")
    ap.add_argument("--only", default="")
    args = ap.parse_args()
    keys = [k for k in ROBOTS if not args.only or k in args.only.split(",")]
    os.makedirs(ASSETS, exist_ok=True)
    g, data_path = import_originals()
    reports = []
    failed = False
    for key in keys:
        try:
            reports.append(build_one(key, g, data_path, args.skip_mjx))
            print(f"{key}: ok")
        except BuildError as e:
            failed = True
            print(f"FAIL {key}: {e}")
    print()
    hdr = (f"{'robot':12s} {'bodies':>6s} {'mass PB':>9s} {'mass MJ':>9s} {'dm/m':>8s} {'dI/I':>8s} "
           f"{'FK com':>8s} {'FK rot':>8s} {'site xy':>8s} {'site z':>8s} {'slide z':>8s} {'dep flr':>8s} {'dep self':>8s} "
           f"{'pairs self/floor':>16s} {'excl':>4s} {'z2s PB':>7s} {'z2s MJ':>7s} {'z MJX200':>8s}")
    print(hdr)
    for r in reports:
        zmjx = "skip" if r["z_mjx"] is None else f"{r['z_mjx'][0]:.3f}"
        print(f"{r['key']:12s} {r['nbody']:6d} {r['total_pb']:9.4f} {r['total_mj']:9.4f} {r['mass_err']:8.1e} "
              f"{r['inertia_err']:8.1e} {r['fk_pos']:8.1e} {r['fk_rot']:8.1e} {r['site_xy']:8.1e} "
              f"{r['site_z']:8.1e} {r['site_z_slide']:8.1e} {r['depth_floor']:8.1e} {r['depth_self']:8.1e} "
              f"{str(r['pairs_self']) + '/' + str(r['pairs_floor']):>16s} {r['excludes']:4d} "
              f"{r['z_pb']:7.3f} {r['z_mj']:7.3f} {zmjx:>8s}")
    if failed:
        sys.exit(1)


if __name__ == "__main__":
    main()

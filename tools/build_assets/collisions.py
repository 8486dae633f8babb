"""Collision filtering: the <contact><exclude> pairs that make MuJoCo's colliding geom pairs
PyBullet's (self collision with all parents excluded, both group/mask tests)."""
from __future__ import annotations

import itertools

import mujoco

from tools.build_assets.options import check


def body_name(m, b):
  return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)


def mujoco_pair_allowed(m, g1, g2, excluded):
  b1, b2 = m.geom_bodyid[g1], m.geom_bodyid[g2]
  if b1 == b2:
    return False
  if not ((m.geom_contype[g1] & m.geom_conaffinity[g2])
          or (m.geom_contype[g2] & m.geom_conaffinity[g1])):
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
  if not ((m.geom_contype[g1] & m.geom_conaffinity[g2])
          and (m.geom_contype[g2] & m.geom_conaffinity[g1])):
    return False
  return not (b1 in ancestors(m, b2) or b2 in ancestors(m, b1))


def collision_sets(m, excluded):
  ng = m.ngeom
  mj, bl = set(), set()
  for g1, g2 in itertools.combinations(range(ng), 2):
    if mujoco_pair_allowed(m, g1, g2, excluded):
      mj.add((g1, g2))
    if bullet_pair_allowed(m, g1, g2):
      bl.add((g1, g2))
  return mj, bl


def compute_excludes(m):
  mj, bl = collision_sets(m, set())
  extra = mj - bl
  pairs = set()
  for g1, g2 in extra:
    b1, b2 = sorted((m.geom_bodyid[g1], m.geom_bodyid[g2]))
    check(b1 in ancestors(m, b2) or b2 in ancestors(m, b1),
          f"MuJoCo allows a pair PyBullet forbids that is not ancestral: "
          f"{body_name(m, b1)} / {body_name(m, b2)}")
    pairs.add((b1, b2))
  # Bullet must not allow something MuJoCo cannot do
  check(bl <= mj, "PyBullet allows geom pairs MuJoCo filters")
  names = [(body_name(m, a), body_name(m, c)) for a, c in sorted(pairs)]
  return names


def pair_counts(m):
  excluded = set()
  for i in range(m.nexclude):
    sig = m.exclude_signature[i]
    a, c = sig >> 16, sig & 0xFFFF
    excluded.add((min(a, c), max(a, c)))
  mj, bl = collision_sets(m, excluded)
  check(mj == bl, "after excludes, MuJoCo and PyBullet collision pair sets differ")
  floor = sum(1 for g1, g2 in mj if m.geom_bodyid[g1] == 0 or m.geom_bodyid[g2] == 0)
  return {"self": len(mj) - floor, "floor": floor, "pairs": mj}

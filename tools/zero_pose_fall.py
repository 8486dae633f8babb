#!/usr/bin/env python
"""Why the ports balance longer than Bullet from the exact q = 0 pose, and Bullet's joint-limit
rule (issue 11 item 4; PARITY.md note H).

    PYTHONPATH=. python tools/zero_pose_fall.py --robot hopper
    PYTHONPATH=. python tools/zero_pose_fall.py --robot humanoid --limit-rule --episodes 100

1. Zero action from q = 0 (every joint and speed 0, as check 6's row): the fall step in each
   engine, then the port started from Bullet's own state after k steps (does the port fall when
   Bullet does once it has Bullet's state?), and Bullet started from the port's state; and both
   engines from q = 0 with the first actuated joint moved by a small eps.
2. Bullet's contacts in the first steps on the floor (getContactPoints per substep: the points
   of the robot's links, their normal and lateral forces).
3. Bullet's joint-limit rule: one joint (``--joint``) put beyond its limit by a given violation,
   the robot in the air, one substep of zero torque: the joint speed after it, as a multiple of
   violation / h.
4. Random-policy episodes from the original's reset states, the same action sequences in both
   engines: joints_at_limit and electricity per step, the fraction of joint-steps beyond a limit;
   and one step of each engine from the same 200 recorded Bullet states (the recorded actions).
``--limit-rule`` runs the port (1, 4) with Bullet's rule of 3 emulated: every limited hinge
that is 0 < r <= 0.04 rad beyond its range gets the direct-form limit solref (-0.2 / h^2,
-1 / h), which drives its speed to 0.2 r / h back into the range in one substep, as Bullet's
ERP 0.2 does; deeper violations keep the asset's (0, -200). An experiment, not the port's model.
"""
from __future__ import annotations

import argparse
import types

import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from envdesign_jax.env import physics
from envdesign_jax.parity import bridge as O
from envdesign_jax.parity.checks.free_flight import port_steps
from envdesign_jax.parity.port import get_port

H = 0.0165 / 4          # Bullet's substep
ERP, DEEP = 0.2, 0.04   # measured by part 3: correction 0.2 r / h for violations r <= 0.04 rad


def emulate_bullet_limits():
  """Patches the port's mjx.step (env/physics.py) to apply Bullet's limit rule (see above)."""
  def step(m, d):
    hinge = np.flatnonzero(np.asarray(m.jnt_limited) & (np.asarray(m.jnt_type) == 3))
    lo, hi = jnp.asarray(m.jnt_range)[hinge, 0], jnp.asarray(m.jnt_range)[hinge, 1]
    q = d.qpos[np.asarray(m.jnt_qposadr)[hinge]]
    r = jnp.maximum(q - hi, lo - q)
    shallow = (r > 0) & (r <= DEEP)
    ref = jnp.asarray(m.jnt_solref)
    ref = ref.at[hinge, 0].set(jnp.where(shallow, -ERP / H ** 2, ref[hinge, 0]))
    ref = ref.at[hinge, 1].set(jnp.where(shallow, -1.0 / H, ref[hinge, 1]))
    return mjx.step(m.replace(jnt_solref=ref), d)
  physics.mjx = types.SimpleNamespace(step=step)


def fall_step(terminated):
  t = np.nonzero(terminated > 0)[0]
  return int(t[0]) + 1 if len(t) else None


def bullet_run(env, s0, n, nact, until_done=True):
  O.set_state(env, s0)
  states, fall = [], None
  for t in range(n):
    _, _, done, _ = O.step(env, np.zeros(nact))
    states.append(O.get_state(env))
    if done and fall is None:
      fall = t + 1
      if until_done:
        break
  return states, fall


def zero_pose(env, pr, nact, steps=300):
  z0 = O.zero_state(env)
  tb, fb = bullet_run(env, z0, steps, nact)
  pm = port_steps(pr, [z0], np.zeros((1, steps, nact)))
  print(f"1. zero action from q = 0: fall step Bullet {fb}, port {fall_step(pm['terminated'][0])}")
  ks = [k for k in (1, 2, 5, 6, 8, 10, 14, 21, 31) if k < (fb or steps) - 1]
  pb = port_steps(pr, [tb[k - 1] for k in ks], np.zeros((len(ks), steps, nact)))
  for i, k in enumerate(ks):
    f = fall_step(pb["terminated"][i])
    fm = None if f is None else k + f
    s = pr.to_bullet(pm["qpos"][0, k - 1], pm["qvel"][0, k - 1], like=tb[k - 1])
    s.feet_contact = pm["feet"][0, k - 1].astype(np.float64)
    f = bullet_run(env, s, steps, nact)[1]
    print(f"   after step {k:2d}: the port from Bullet's state falls at {fm}; Bullet from the "
          f"port's state at {None if f is None else k + f}")
  eps = (1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, -1e-6, -1e-4, -1e-3)
  j = O.layout(env).actuated[0]
  starts = [z0.copy() for _ in eps]
  for s, e in zip(starts, eps):
    s.q[j] += e
  pe = port_steps(pr, starts, np.zeros((len(eps), steps, nact)))
  print("   the first actuated joint moved by eps at q = 0: fall steps (eps: Bullet, port) " +
        ", ".join(f"{e:+.0e}: {bullet_run(env, s, steps, nact)[1]}, "
                  f"{fall_step(pe['terminated'][i])}" for i, (e, s) in enumerate(zip(eps, starts))))
  return z0


def first_contacts(env, z0, nact, n_sub=12):
  p, body = env._p, O.layout(env).body
  O.set_state(env, z0)
  seen = 0
  print("2. Bullet's contacts (link: x along the link, distance mm, normal / lateral force N)")
  for t in range(60):
    env.robot.apply_action(np.zeros(nact))
    p.setPhysicsEngineParameter(fixedTimeStep=H, numSubSteps=1)
    for sub in range(4):
      p.stepSimulation()
      cps = p.getContactPoints(bodyA=body)
      if cps and seen < n_sub:
        seen += 1
        pts = "; ".join(f"link {c[3]}: {c[5][0]:+.3f}, {1e3 * c[8]:+.2f}, {c[9]:.1f} / "
                        f"{c[12]:.1f}" for c in cps)
        print(f"   step {t + 1} substep {sub + 1}: {pts}")
    p.setPhysicsEngineParameter(fixedTimeStep=0.0165, numSubSteps=4)
    env.robot.calc_state()


def limit_rule(env, joint):
  p, lay = env._p, O.layout(env)
  lo, hi = p.getJointInfo(lay.body, lay.joints[lay.names.index(joint)])[8:10]
  print(f"3. Bullet's limit on {joint} [{lo:.4f}, {hi:.4f}]: speed after one substep")
  for viol in (0.001, 0.01, 0.03, 0.039, 0.041, 0.05, 0.1, 0.5, -0.01, -0.1):
    qd, rate = O.limit_push_speed(env, joint, viol)
    print(f"   violation {viol:+.3f} rad: qd {qd:+.4f} rad/s = {qd / rate:.3f} x r / h")


def random_costs(robot, env, pr, nact, n_ep, seed=7, max_steps=60):
  lay = O.layout(env)
  act = list(lay.actuated)
  rng_lo = np.array([env._p.getJointInfo(lay.body, lay.joints[j])[8] for j in act])
  rng_hi = np.array([env._p.getJointInfo(lay.body, lay.joints[j])[9] for j in act])
  rng = np.random.default_rng(seed)
  env.seed(seed)
  starts, seqs, b = [], [], {"jal": [], "el": [], "exc": []}
  for _ in range(n_ep):
    O.reset(env)
    starts.append(O.get_state(env))
    seqs.append(rng.uniform(-1.0, 1.0, (max_steps, nact)))
    for a in seqs[-1]:
      _, _, done, _ = O.step(env, a)
      b["el"].append(env.rewards[2])
      b["jal"].append(env.rewards[3])
      q = O.get_state(env).q[act]
      b["exc"].append(np.maximum(q - rng_hi, rng_lo - q))
      if done:
        break
  pm = port_steps(pr, starts, np.stack(seqs))
  m = {"jal": [], "el": [], "exc": []}
  for i in range(n_ep):
    for t in range(max_steps):
      m["jal"].append(pm["joints_at_limit"][i, t])
      m["el"].append(pm["electricity"][i, t])
      q = pr.to_bullet(pm["qpos"][i, t], pm["qvel"][i, t], like=starts[i]).q[act]
      m["exc"].append(np.maximum(q - rng_hi, rng_lo - q))
      if pm["terminated"][i, t] > 0:
        break
  print(f"4. random policy, {n_ep} episodes (at most {max_steps} steps) from the original's "
        "resets, the same actions in each engine:")
  for name, d in (("Bullet", b), ("port", m)):
    exc = np.array(d["exc"])
    print(f"   {name}: {len(d['jal'])} steps, joints_at_limit/step {np.mean(d['jal']):.4f} "
          f"(sd of the mean {np.std(d['jal']) / np.sqrt(len(d['jal'])):.4f}), electricity/step "
          f"{np.mean(d['el']):.4f} (sd of the mean {np.std(d['el']) / np.sqrt(len(d['el'])):.4f});"
          f" joint-steps beyond a limit {np.mean(exc > 0):.4f}, by {np.mean(exc[exc > 0]):.4f}"
          f" rad (mean), {np.percentile(exc[exc > 0], 95):.4f} (p95)")
  tr = [x for x in O.record(robot, 300, seed=11, env=env) if not x.done][:200]
  p1 = port_steps(pr, [x.before for x in tr], np.stack([x.action[None] for x in tr]))
  print(f"   synced, one step from {len(tr)} recorded Bullet states with the recorded actions: "
        f"joints_at_limit/step Bullet {np.mean([x.rewards[3] for x in tr]):.4f}, port "
        f"{p1['joints_at_limit'][:, 0].mean():.4f}; electricity/step Bullet "
        f"{np.mean([x.rewards[2] for x in tr]):.4f}, port {p1['electricity'][:, 0].mean():.4f}")


def main():
  ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
  ap.add_argument("--robot", default="hopper", choices=O.ROBOTS)
  ap.add_argument("--joint", default=None, help="part 3's joint (default: the first actuated)")
  ap.add_argument("--episodes", type=int, default=0, help="part 4's episodes (0: skip)")
  ap.add_argument("--limit-rule", action="store_true", help="emulate Bullet's limit rule")
  a = ap.parse_args()
  if a.limit_rule:
    emulate_bullet_limits()
  env, pr = O.load_original(a.robot), get_port(a.robot)
  nact = len(env.robot.ordered_joints)
  z0 = zero_pose(env, pr, nact)
  first_contacts(env, z0, nact)
  limit_rule(env, a.joint or env.robot.ordered_joints[0].joint_name)
  if a.episodes:
    random_costs(a.robot, env, pr, nact, a.episodes)


if __name__ == "__main__":
  main()

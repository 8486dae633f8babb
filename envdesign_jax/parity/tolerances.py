"""Every bound of the parity checks, named, in one place (PARITY.md says why each is what it is).

``None`` means the row is reported, not asserted.
"""
EXACT = 0                  # counts that must match exactly: joint order, feet, flags, dones

# 1. model
MODEL_REL = 1e-3           # masses, inertias, COMs, axes, anchors, ranges, torques, dt: 0.1 %

# 2 + 3. observation, reward, termination
OBS_ABS = 1e-4             # every observation term group and reward term, absolute
FLAG_BAND = 5e-4           # m: a foot's flag is compared exactly where its floor distance is
                           # farther than this from its flag distance d (Bullet's contact
                           # breaking threshold; MJX's float32 distances may fall either side)

# 4. initial states
KS_STAT_MAX = 0.0873       # two-sample KS statistic, p = 1e-3 critical value for n = m = 1000
RESET_EXACT = 1e-6         # root pose, root joints and velocities at reset

# 5. free flight. One control step is 4 semi-implicit Euler substeps in both engines; MJX runs
# float32 (relative 6e-8 per op), Bullet float64; the joint-space equations are the same (same
# masses, inertias, anchors, torques, Bullet's 0.04 link damping modelled by the port), so the
# velocity change should agree to the float32 round-off of the mass-matrix solve, amplified by the
# conditioning of the mass matrix (~1e3..1e4 for these chains): 1e-3 relative, 1e-3 rad/s.
FREE_ABS = None            # reported; the relative bound below is the asserted one
FREE_REL = 2e-3

# 6. contact dynamics (the engines differ: wide, sanity bounds)
TORSO_1_STEP = 0.01        # m, median torso divergence after 1 synced step
TORSO_10_STEPS = 0.1       # m, after 10
JOINT_1_STEP = 0.05        # rad, median worst-joint divergence after 1 synced step
JOINT_10_STEPS = 0.5       # rad, after 10; wider for the Humanoid: its figure is the max over 17
JOINT_10_STEPS_HUMANOID = 1.0  # joints whose arms and legs touch through self-contacts whose
                           # depths differ by up to 2.2 cm between the engines (tools/build_assets)
FALL_STEP_MIN = 10         # zero action: fall steps within max(10, 0.5 x Bullet's fall step)
FALL_STEP_REL = 0.5
REST_Z = 0.1               # m, zero action: final and lowest torso z
EPISODE_LENGTH_REL = 0.5   # random policy: mean episode length, relative
RETURN_REL = 0.1           # random policy: mean return within 10 % (of max(|Bullet's|, 1)), an
                           # equivalence bound; Welch's t is reported beside it (PARITY.md, note G)
FLAG_FRACTION_ABS = 0.05   # random policy: fraction of steps each foot is flagged, absolute
ALIVE_PER_STEP_ABS = 0.1   # HalfCheetah's alive per step (+-1: 0.1 = 0.05 of the steps flipped)

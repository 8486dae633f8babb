#!/usr/bin/env bash
# The package as a user gets it (issue 15; CI runs it after `make test` as `make check-wheel`):
#   1. builds the wheel from a clean copy of the tracked and unignored files (nothing stale from a
#      build/ folder), in a temporary folder outside the repository;
#   2. installs it, not editable, with its dependencies and the gym extra into a fresh venv there
#      (pip's default cache is used, so after `make test` the downloads are cached);
#   3. from a folder outside the repository: `import envdesign_jax` prints nothing; every robot
#      is made from the packaged MJCF and one vmapped step taken; envdesign-train runs a few
#      thousand Hopper steps and writes run_info.json (no commit: not a git checkout);
#      envdesign-eval, envdesign-parity and envdesign-study answer --help;
#      gymnasium's check_env passes on the gymnasium env (envdesign_jax.gymnasium_env).
# Usage: tools/check_wheel.sh [PYTHON]  (default python3); KEEP=1 keeps the temporary folder.
set -euo pipefail
REPO="$(cd "$(dirname "$0")/.." && pwd)"
PY="${1:-python3}"
WORK="$(mktemp -d)"
if [ "${KEEP:-0}" = 1 ]; then echo "check_wheel: keeping $WORK"; else trap 'rm -rf "$WORK"' EXIT; fi
T0=$SECONDS
step() { echo "[check_wheel +$((SECONDS - T0)) s] $*"; }
case "$WORK" in "$REPO"/*) echo "check_wheel: $WORK is inside the repository" >&2; exit 1;; esac
export JAX_PLATFORMS="${JAX_PLATFORMS:-cpu}"
# the compile-time flags of tests/conftest.py (XLA's CPU fusion emitters double MJX compiles),
# unless XLA_FLAGS is set; set below only where the installed XLA knows them (jaxlib 0.11 aborts
# on --xla_cpu_use_fusion_emitters)
FAST_FLAGS="--xla_cpu_use_fusion_emitters=false --xla_cpu_parallel_codegen_split_count=1"
FAST_FLAGS="$FAST_FLAGS --xla_llvm_disable_expensive_passes=true"

step "copying the source to $WORK/src"
mkdir -p "$WORK/src" "$WORK/dist" "$WORK/run"
(cd "$REPO" && git ls-files -co --exclude-standard -z | xargs -0 -I{} sh -c \
  'test -f "$1" && mkdir -p "$2/$(dirname "$1")" && cp "$1" "$2/$1" || true' _ {} "$WORK/src")

step "fresh venv ($("$PY" --version))"
"$PY" -m venv "$WORK/venv"
V="$WORK/venv/bin"
"$V/pip" install -q --upgrade pip

step "building the wheel"
"$V/pip" wheel -q --no-deps -w "$WORK/dist" "$WORK/src"
WHL="$(ls "$WORK"/dist/envdesign_jax-*.whl)"
step "built $(basename "$WHL")"

step "installing it with its dependencies and the gym extra"
# --no-compile: no .pyc for the thousands of files never imported here (halves install and cleanup)
"$V/pip" install -q --no-compile "$WHL[gym]"
"$V/pip" check

cd "$WORK/run"
if [ -z "${XLA_FLAGS:-}" ]; then
  if XLA_FLAGS="$FAST_FLAGS" "$V/python" -c "import jax.numpy as j; j.zeros(1).block_until_ready()" \
      > /dev/null 2>&1; then
    export XLA_FLAGS="$FAST_FLAGS"
  fi
fi
step "jax $("$V/python" -c "import jax; print(jax.__version__)"), XLA_FLAGS='${XLA_FLAGS:-}'"
step "import envdesign_jax (must print nothing)"
out="$("$V/python" -c "import envdesign_jax" 2>&1)"
if [ -n "$out" ]; then echo "check_wheel: import envdesign_jax printed:"; echo "$out"; exit 1; fi

step "each robot made from the packaged MJCF; one vmapped step"
"$V/python" - <<'EOF'
import os

import jax
import jax.numpy as jnp
import numpy as np

import envdesign_jax as E
from envdesign_jax import robots

site = os.path.dirname(os.path.dirname(E.__file__))
assert robots.ASSETS_DIR == os.path.join(site, "envdesign_jax", "assets"), robots.ASSETS_DIR
assert "site-packages" in robots.ASSETS_DIR, robots.ASSETS_DIR
for name, spec in E.ROBOTS.items():
  env = E.make(name)
  assert env.action_size == spec.action_size and env.observation_size == spec.obs_size, name
  print(f"  {name}: obs {env.observation_size}, actions {env.action_size}")
env = E.make("hopper")
n = 4
batch = E.batch_params(env, n)
state = jax.jit(jax.vmap(env.reset_state))(batch, jax.random.split(jax.random.PRNGKey(0), n))
state = jax.jit(jax.vmap(env.step_state))(batch, state, jnp.zeros((n, env.action_size)))
obs = np.asarray(state.obs)
assert obs.shape == (n, env.observation_size) and np.isfinite(obs).all(), obs
assert np.isfinite(np.asarray(state.reward)).all()
print(f"  hopper: vmapped step over {n} envs, rewards {np.round(np.asarray(state.reward), 3)}")
EOF

step "envdesign-train: Hopper, 2 seeds x 3000 env steps"
"$V/envdesign-train" --robot hopper --small --seeds 2 --steps 3000 --start-steps 1000 \
  --eval-every 1500 --eval-episodes 1 --hidden 16,16 --batch-size 32 --run-dir "$WORK/run/r"
"$V/python" - "$WORK/run/r" <<'EOF'
import json
import os
import sys

import pandas as pd

d = sys.argv[1]
df = pd.read_csv(os.path.join(d, "curves.csv"))
assert sorted(set(df.env_steps)) == [0, 1500, 3000] and set(df.seed) == {0, 1}, df
(rec,) = json.load(open(os.path.join(d, "run_info.json")))
assert rec["git"]["commit"] is None and rec["git"]["dirty"] is None, rec["git"]
assert os.path.basename(rec["command"][0]) == "envdesign-train", rec["command"]
assert rec["packages"]["envdesign_jax"] == "0.1.0" and rec["packages"]["mujoco"], rec["packages"]
assert rec["periods_at_end"] == 2 and rec["devices"], rec
print(f"  curves.csv and run_info.json ok (packages {rec['packages']})")
EOF

for script in envdesign-eval envdesign-parity envdesign-study; do
  if [ ! -x "$V/$script" ]; then
    echo "check_wheel: console script $script missing" >&2; exit 1
  fi
  step "$script --help"
  "$V/$script" --help > help.txt 2>&1 || { cat help.txt; exit 1; }
  head -1 help.txt
  if grep -q "Failed to import" help.txt; then cat help.txt; exit 1; fi
done

step "import envdesign_jax.gymnasium_env (must print nothing)"
out="$("$V/python" -c "import envdesign_jax.gymnasium_env" 2>&1)"
if [ -n "$out" ]; then echo "check_wheel: the import printed:"; echo "$out"; exit 1; fi
# the render checks need an OpenGL context (MUJOCO_GL=egl/osmesa on a machine without a
# display): the gymnasium tests cover them; here the API checks
step "gymnasium check_env on envdesign_jax/HopperBulletEnv-v0 (render checks skipped)"
"$V/python" - <<'EOF'
import gymnasium
from gymnasium.utils.env_checker import check_env

import envdesign_jax.gymnasium_env  # noqa: F401  (registers the ids)

env = gymnasium.make("envdesign_jax/HopperBulletEnv-v0")
check_env(env.unwrapped, skip_render_check=True)
print("  check_env passed")
EOF
step "wheel check passed"

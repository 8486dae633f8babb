#!/usr/bin/env bash
# The system libraries the tests need beyond Python packages: MuJoCo's renderer draws headless
# through EGL (Mesa's software driver) in the render and gymnasium rgb_array tests. Installed
# with apt-get when they are missing and apt-get is there (as root or through sudo); otherwise a
# line says so and the render tests fail (they need a GL context).
set -uo pipefail
if ldconfig -p 2>/dev/null | grep -q libEGL_mesa; then exit 0; fi
if ! command -v apt-get > /dev/null; then
  echo "install_sysdeps: no libEGL_mesa and no apt-get: the render tests need them and will fail"; exit 0
fi
SUDO=$([ "$(id -u)" = 0 ] || echo sudo)
$SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends \
  libegl1 libegl-mesa0 libgl1-mesa-dri > /dev/null \
  || echo "install_sysdeps: apt-get failed: the render tests need them and will fail"

"""What pyproject.toml cannot say: the top-level assets/ (the MJCF source, written by
tools/build_assets) ships inside the wheel as the package data envdesign_jax/assets/*.xml, where
envdesign_jax.robots.ASSETS_DIR finds it in an installed copy. Everything else is in
pyproject.toml."""
from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["envdesign_jax", "envdesign_jax.*"]) + ["envdesign_jax.assets"],
    package_dir={"envdesign_jax.assets": "assets"},
)

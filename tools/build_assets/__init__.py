"""assets/*.xml built from the PyBullet originals: ``python -m tools.build_assets``.

Stages: extract.py (the Bullet multibody) + source.py (the source MJCF) -> assemble.py (bodies,
joints, geoms, sites) -> writer.py + collisions.py (the MJCF text, its excludes) -> verify_model.py
and verify_dynamics.py (the written model against PyBullet). options.py: the physics options.
"""

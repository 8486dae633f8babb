"""The MJX ports against the ORIGINAL PyBullet locomotion envs (``pybullet_envs`` in the wheel).

``bridge``: load an original env, read/write its full state, record random-action transitions.
``convert``: a state both ways between PyBullet's conventions and the MuJoCo model's qpos/qvel.
``port``: the port run on (converted) Bullet states through the env's public hooks.
``checks``: the six checks; ``tolerances``: every bound; ``rows``: a row and its table;
``report`` (+ the prose in ``text``): PARITY.md, also ``python -m envdesign_jax.parity``.
"""

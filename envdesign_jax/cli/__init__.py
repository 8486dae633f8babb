"""The command lines: ``python -m envdesign_jax.train`` (cli.train) and
``python -m envdesign_jax.evaluate`` (cli.evaluate)."""

"""``python -m envdesign_jax.evaluate``: the evaluate command line (envdesign_jax.cli.evaluate)."""
import sys

from envdesign_jax.cli.evaluate import main

if __name__ == "__main__":
  sys.exit(main())

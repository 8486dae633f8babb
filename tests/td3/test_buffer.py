"""The replay buffer: wrap-around and sampling from the filled part only."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from envdesign_jax.td3 import buffer as buffer_lib


def _fill(buf, values):
  for v in values:
    buf = buffer_lib.add(buf, jnp.full((2,), v), jnp.full((1,), v), v, jnp.full((2,), v + 0.5),
                         0.0, 1.0)
  return buf


def test_buffer_wraps_around_and_overwrites_oldest():
  buf = _fill(buffer_lib.init(5, 2, 1), [float(i) for i in range(8)])
  assert int(buf.size) == 5 and int(buf.ptr) == 3
  # slots 0..2 hold the newest (5, 6, 7); 3, 4 still the older 3, 4; 0, 1, 2 are gone
  np.testing.assert_array_equal(np.asarray(buf.reward), [5.0, 6.0, 7.0, 3.0, 4.0])
  np.testing.assert_array_equal(np.asarray(buf.obs[:, 0]), [5.0, 6.0, 7.0, 3.0, 4.0])
  np.testing.assert_array_equal(np.asarray(buf.next_obs[:, 1]), [5.5, 6.5, 7.5, 3.5, 4.5])
  assert np.all(np.asarray(buf.truncated) == 1.0) and np.all(np.asarray(buf.terminated) == 0.0)


def test_buffer_samples_only_filled_part():
  buf = _fill(buffer_lib.init(100, 2, 1), [10.0, 11.0, 12.0])
  b = buffer_lib.sample(buf, jax.random.PRNGKey(0), 1000)
  assert set(np.unique(np.asarray(b.reward)).tolist()) == {10.0, 11.0, 12.0}
  np.testing.assert_array_equal(np.asarray(b.obs[:, 0]), np.asarray(b.reward))
  np.testing.assert_array_equal(np.asarray(b.next_obs[:, 0]), np.asarray(b.reward) + 0.5)

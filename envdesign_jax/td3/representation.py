"""The study's pre-trained representation factor: a trained actor without its output layer."""
from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

from envdesign_jax.td3.networks import Networks


def frozen_representation(nets: Networks, actor_params) -> Callable:
  """The study's pre-trained representation: a trained actor without its output layer, frozen.

  Returns ``phi(x) -> [..., hidden_sizes[-1]]``, the actor's last hidden layer (ReLU) with the
  trained weights held as constants behind ``stop_gradient``; pass it as
  ``make_train(..., representation=phi)`` to give a new agent phi(obs) as its state. The
  trained actor must have no extra (phase) inputs.
  """
  if nets.extra_dims or nets.representation is not None:
    raise ValueError("frozen_representation needs a plain actor (extra_dims=0, no representation)")
  layers = actor_params["params"]
  names = sorted(layers, key=lambda n: int(n.split("_")[-1]))[:-1]   # drop the output layer
  weights = [(jnp.asarray(layers[n]["kernel"]), jnp.asarray(layers[n]["bias"])) for n in names]

  def phi(x):
    for w, b in weights:
      x = jax.nn.relu(x @ jax.lax.stop_gradient(w) + jax.lax.stop_gradient(b))
    return x

  return phi

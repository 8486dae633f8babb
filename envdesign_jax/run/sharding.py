"""The batched program of a run: TD3's init and evaluation period, vmapped over conditions and
seeds, jitted, and split over the devices (a one-axis Mesh over the seed axis, shard_map)."""
from __future__ import annotations

import math
import os
import time

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

from envdesign_jax.td3 import TD3


class BatchedProgram:
  """Jitted, vmapped (conditions outer, seeds inner) ``init`` and ``period`` of one TD3, with
  the seed axis spread over ``devices`` (default: every device JAX sees, all hosts included).

  init(keys [S], tp [C]) -> state [C, S]; period(state, period, tp, ep, ap) -> (state, metrics
  [C, S]) runs evaluation period ``period`` (-1: only the step-0 evaluation, a program of its
  own); the state is donated; no conditional: the start phase is arithmetic (td3.program).
  tp, ep, ap: train env params, eval env params, agent params, each [C].
  ``compile(state, tp, ep, ap)`` compiles ahead (once per shape) and returns seconds.

  On one device this is the plain vmapped program. On n > 1 devices both functions are
  ``shard_map``s over a one-axis ``Mesh`` ("runs"): each device runs the same vmapped program on
  its S / n seeds of every condition (the runs are independent, so nothing crosses devices);
  S must then be a multiple of n -- ``pad_seeds`` says how many seeds to add (train_run adds
  and drops them). The per-seed result does not depend on n.

  Every device also gets at least MIN_SEEDS_PER_DEVICE seeds: XLA compiles a size-1 vmapped
  axis differently (the degenerate axis is dropped and other kernels chosen; measured on Hopper:
  a lone seed's step-0 test return differs in the 6th digit and the curves part as learning
  starts), while any per-device batch of 2 or more gives a seed bit-identical results. So a lone
  seed runs beside a padding seed, and a seed's result does not depend on the batch it is in.
  """

  MIN_SEEDS_PER_DEVICE = 2

  AXIS = "runs"

  def __init__(self, td3: TD3, devices=None):
    self.td3 = td3
    self.devices = list(jax.devices() if devices is None else devices)
    self.n_devices = len(self.devices)
    self.mesh = Mesh(np.array(self.devices), (self.AXIS,))
    init = jax.vmap(jax.vmap(td3.init, in_axes=(0, None)), in_axes=(None, 0))
    period = jax.vmap(jax.vmap(td3.run_period, in_axes=(0, None, None, None, None)),
                      in_axes=(0, None, 0, 0, 0))
    evaluate = jax.vmap(jax.vmap(td3.evaluate, in_axes=(0, None, None)), in_axes=(0, 0, 0))
    self._init_unsharded = init
    runs = P(None, self.AXIS)                      # [condition, seed, ...]: seeds split
    self.run_sharding = NamedSharding(self.mesh, runs)
    self.replicated = NamedSharding(self.mesh, P())
    if self.n_devices > 1:
      # check_vma off: nothing crosses devices, and the per-run loops start from constants
      init = jax.shard_map(init, mesh=self.mesh, in_specs=(P(self.AXIS), P()), out_specs=runs,
                           check_vma=False)
      period = jax.shard_map(period, mesh=self.mesh, in_specs=(runs, P(), P(), P(), P()),
                             out_specs=(runs, runs), check_vma=False)
      evaluate = jax.shard_map(evaluate, mesh=self.mesh, in_specs=(runs, P(), P()),
                               out_specs=(runs, runs), check_vma=False)
    self._init = jax.jit(init)
    self._evaluate = jax.jit(evaluate, donate_argnums=0)
    self._period = jax.jit(period, donate_argnums=0)
    self._compiled: dict = {}

  def pad_seeds(self, n_seeds: int) -> int:
    """How many seeds to add so that every device gets as many, and at least
    MIN_SEEDS_PER_DEVICE."""
    per = max(self.MIN_SEEDS_PER_DEVICE, -(-n_seeds // self.n_devices))
    return per * self.n_devices - n_seeds

  def describe(self, n_cond: int, n_seeds: int) -> str:
    """How the work is split, in words."""
    pad = self.pad_seeds(n_seeds)
    kinds = sorted({f"{d.platform}:{d.device_kind}" for d in self.devices})
    per = (n_seeds + pad) // self.n_devices
    text = (f"{n_cond} condition(s) x {n_seeds} seed(s) on {self.n_devices} device(s) "
            f"({', '.join(kinds)}; {jax.process_count()} process(es))")
    if self.n_devices > 1:
      text += f": seeds split over the devices, {per} per device for each condition"
    if pad:
      text += (f" ({pad} padding seed(s) added and dropped: every device runs at least "
               f"{self.MIN_SEEDS_PER_DEVICE} seeds, so a seed's result is that of any batch)")
    return text

  def check_memory(self, template, what: str = "the run") -> float:
    """Refuses (ValueError, with the figures) a state that cannot fit: the bytes of
    ``template`` (replay buffers, env states, networks) per device against the device's memory
    (a GPU's bytes_limit; a CPU's physical memory, shared by its devices). Returns GB needed."""
    need = sum(math.prod(x.shape) * np.dtype(x.dtype).itemsize
               for x in jax.tree.leaves(template) if hasattr(x, "shape")
               and not jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)) / self.n_devices
    dev = self.devices[0]
    stats = dev.memory_stats() if dev.platform != "cpu" else None
    if stats and stats.get("bytes_limit"):
      have, where = float(stats["bytes_limit"]), f"{dev.device_kind} memory"
    else:
      try:
        have = float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
      except (ValueError, OSError, AttributeError):
        return need / 1e9
      local = max(1, sum(d.process_index == jax.process_index() for d in self.devices))
      have, where = have / local, "host memory" + (f" / {local} devices" if local > 1 else "")
    if need > 0.9 * have:
      raise ValueError(f"{what} needs about {need / 1e9:.1f} GB per device for its state "
                       f"(replay buffers of every condition x seed, env states, networks), more "
                       f"than the {have / 1e9:.1f} GB of {where}: lower --steps or "
                       "--buffer-size, or train fewer seeds or conditions per run")
    return need / 1e9

  def template(self, keys, tp):
    """The state's shapes for keys [S] (any S)."""
    return jax.eval_shape(self._init_unsharded, keys, tp)

  def place(self, tree, sharding=None):
    """``tree`` as global arrays laid out for the program (seeds split, or replicated)."""
    if self.n_devices == 1:
      return tree
    sh = sharding or self.run_sharding

    def put(x):
      if jax.process_count() == 1:
        return jax.device_put(x, sh)
      x = np.asarray(jax.device_get(x))
      return jax.make_array_from_callback(x.shape, sh, lambda idx: x[idx])
    return jax.tree.map(put, tree)

  def init(self, keys, tp):
    if self.n_devices > 1:
      keys = self.place(keys, NamedSharding(self.mesh, P(self.AXIS)))
      tp = self.place(tp, self.replicated)
    f = self._compiled.get(("init", self._signature((keys, tp))), self._init)
    return f(keys, tp)

  def _lay_out_empty(self, state):
    """``state`` with its zero-size leaves (MJX data has some) laid out as the program expects:
    XLA gives a program's zero-size outputs a sharding of its own, which the compiled period
    then refuses as a sharding mismatch. They hold no data, so this moves nothing."""
    if self.n_devices == 1:
      return state

    def fix(x):
      if (x.size or getattr(x, "sharding", None) == self.run_sharding
          or jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)):
        return x
      return jax.make_array_from_callback(x.shape, self.run_sharding,
                                          lambda idx: np.zeros(x.shape, x.dtype)[idx])
    return jax.tree.map(fix, state)

  @staticmethod
  def _signature(args):
    leaves, treedef = jax.tree.flatten(args)
    return treedef, tuple((tuple(x.shape), str(x.dtype)) for x in leaves)

  def _lower_args(self, state, tp, ep, ap):
    if self.n_devices == 1:
      return state, tp, ep, ap
    shape = lambda sh: (lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=sh))
    return (jax.tree.map(shape(self.run_sharding), state),
            *(jax.tree.map(shape(self.replicated), t) for t in (tp, ep, ap)))

  def _lower_keys(self, keys):
    if self.n_devices == 1:
      return keys
    return jax.ShapeDtypeStruct(keys.shape, keys.dtype,
                                sharding=NamedSharding(self.mesh, P(self.AXIS)))

  def compile(self, state, tp, ep, ap, keys=None) -> float:
    """Compiles the evaluation-period program for ``state`` (a template: shapes suffice) and
    these params into the program's cache; with ``keys`` (the run's [S] keys) also the programs
    a fresh run starts with, init and the step-0 evaluation. Returns the seconds it took (0.0:
    all of them were compiled already); ``init`` and ``period`` then use what is cached."""
    jobs = [(self._signature((state, tp, ep, ap)), "period")]
    if keys is not None:
      jobs += [(("init", self._signature((keys, tp))), "init"),
               (("evaluate", self._signature((state, ep, ap))), "evaluate")]
    todo = [(sig, what) for sig, what in jobs if sig not in self._compiled]
    if not todo:
      return 0.0
    t = time.time()
    lstate, ltp, lep, lap = self._lower_args(state, tp, ep, ap)
    for sig, what in todo:
      if what == "period":
        lowered = self._period.lower(lstate, jnp.int32(0), ltp, lep, lap)
      elif what == "init":
        lowered = self._init.lower(self._lower_keys(keys), ltp)
      else:
        lowered = self._evaluate.lower(lstate, lep, lap)
      self._compiled[sig] = lowered.compile()
    return time.time() - t

  def period(self, state, period: int, tp, ep, ap):
    """One period (``period`` -1: the step-0 evaluation alone, its own small program). Over
    several hosts, pass tp/ep/ap laid out once by ``place(t, replicated)`` (train_run does); on
    one host JAX moves them to the mesh itself."""
    state = self._lay_out_empty(state)
    if period < 0:
      f = self._compiled.get(("evaluate", self._signature((state, ep, ap))), self._evaluate)
      return f(state, ep, ap)
    f = self._compiled.get(self._signature((state, tp, ep, ap)), self._period)
    return f(state, jnp.int32(period), tp, ep, ap)


def fetch(tree):
  """Host numpy copies of (possibly sharded, possibly multi-host) arrays."""
  if jax.process_count() > 1:
    return multihost_utils.process_allgather(tree, tiled=True)
  return jax.device_get(tree)

"""Small PyTree helpers shared by the trainer and the guidance parts."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp


def keep_where(cond: jax.Array, old, new):
    """``old`` where ``cond`` (a masked update), else ``new``; leaf by leaf."""
    return jax.tree.map(lambda o, n: jnp.where(cond, o, n), old, new)


def over_runs(fn, num_runs: int, in_axes=0):
    """``jax.vmap(fn, in_axes)`` over the runs axis; for one run, ``fn`` of that run's slices
    (arguments of axis None as they are) with the axis given back to its outputs: a size-1 vmap
    runs slower (hopper's 1-run epoch on a CPU, with ``CPU_STEP_OPTIONS``: 1.17 vs 1.42 s,
    bench/results/compile-cpu/paper_speed-runs1-2-7d1f550-vs-f1e852b.json)."""
    if num_runs != 1:
        return jax.vmap(fn, in_axes=in_axes)

    @functools.wraps(fn)  # its name: the program's
    def one(*args):
        axes = in_axes if isinstance(in_axes, (tuple, list)) else (in_axes,) * len(args)
        args = [a if ax is None else jax.tree.map(lambda x: x[0], a) for a, ax in zip(args, axes)]
        return jax.tree.map(lambda x: x[None], fn(*args))

    return one

"""Compatibility shims between Brax 0.14.2 and current JAX (used around Brax's own trainers)."""

from __future__ import annotations

import contextlib

import jax
import jax.numpy as jnp


def _device_put_replicated(x, devices):
    """Drop-in for ``jax.device_put_replicated`` (removed in JAX 0.10; Brax 0.14.2 calls it).

    Replicates through an identity ``pmap`` over Brax's axis name ``"i"``, so the training state
    carries exactly the sharding (a mesh over axis ``"i"``) that Brax's pmapped training epoch
    returns: the epoch then compiles once. With a ``device_put`` onto another mesh (or a pmap
    without ``axis_name``) the second epoch silently recompiles the whole training step.
    """
    devices = list(devices)
    stacked = jax.tree.map(lambda a: jnp.stack([jnp.asarray(a)] * len(devices)), x)
    return jax.pmap(lambda t: t, axis_name="i", devices=devices)(stacked)


@contextlib.contextmanager
def brax_jax_compat():
    """Temporarily restores ``jax.device_put_replicated`` for ``brax...ppo.train``.

    Brax 0.14.2's ``ppo/train.py`` (and ``training/pmap.py``) still call it; JAX 0.10 turned it
    into an AttributeError. Only installed when missing, removed again afterwards.
    """
    try:
        jax.device_put_replicated  # noqa: B018
        missing = False
    except AttributeError:
        missing = True
    if missing:
        jax.device_put_replicated = _device_put_replicated
    try:
        yield missing
    finally:
        if missing:
            del jax.device_put_replicated

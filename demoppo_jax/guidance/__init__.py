"""Demonstration guidance methods behind one interface (``base.Guidance``), keyed by
``lfd.method``: kmeans (the paper's), bc_init, dapg, bc_aux."""

from demoppo_jax.guidance.base import AuxBatch, DemoFrames, EpochContext, Guidance
from demoppo_jax.guidance.bc import BCAux, BCInit
from demoppo_jax.guidance.dapg import DAPG
from demoppo_jax.guidance.kmeans import KMeansGuidance

METHODS: dict[str, type[Guidance]] = {
    c.name: c for c in (KMeansGuidance, BCInit, DAPG, BCAux)
}  # fmt: skip


def label(method: str) -> str:
    """How tables, curves and the run log name ``lfd.method`` (its name when unregistered)."""
    return METHODS[method].label if method in METHODS else method


def make(cfg, networks, capacity: int) -> Guidance:
    """The ``lfd.method`` of ``cfg`` (an ``LfDConfig``)."""
    return METHODS[cfg.method](cfg, networks, capacity)


__all__ = ["METHODS", "label", "AuxBatch", "DemoFrames", "EpochContext", "Guidance", "make"]

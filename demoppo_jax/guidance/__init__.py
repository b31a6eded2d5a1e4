"""Demonstration guidance methods behind one interface (``base.Guidance``), keyed by
``lfd.method``: kmeans (the paper's), bc_init, dapg, bc_aux."""

from demoppo_jax.guidance.base import AuxBatch, DemoFrames, EpochContext, Guidance
from demoppo_jax.guidance.bc import BCAux, BCInit
from demoppo_jax.guidance.dapg import DAPG
from demoppo_jax.guidance.kmeans import KMeansGuidance

METHODS: dict[str, type[Guidance]] = {
    c.name: c for c in (KMeansGuidance, BCInit, DAPG, BCAux)
}  # fmt: skip


def register(cls: type[Guidance]) -> type[Guidance]:
    """Adds a method to the registry under ``cls.name`` (usable as a class decorator): from then
    on ``lfd.method=<name>`` trains it, from Python or the CLI. A name taken by another class is
    refused."""
    name = getattr(cls, "name", None)
    if not (isinstance(cls, type) and issubclass(cls, Guidance)) or not isinstance(name, str):
        raise TypeError(f"{cls!r}: a guidance method is a Guidance subclass with a str name")
    if METHODS.get(name, cls) is not cls:
        raise ValueError(f"lfd.method {name!r} is already registered ({METHODS[name].__name__})")
    METHODS[name] = cls
    return cls


def validate(config) -> None:
    """A ``TrainConfig``'s guidance settings against the registry: ``ConfigError`` naming the bad
    value and the registered methods (``make_train`` and the CLI call it before compiling)."""
    from demoppo_jax.config import ConfigError

    method = config.lfd.method
    if method not in METHODS:
        raise ConfigError(f"lfd.method must be one of {', '.join(METHODS)}; got {method!r}")


def label(method: str) -> str:
    """How tables, curves and the run log name ``lfd.method`` (its name when unregistered)."""
    return METHODS[method].label if method in METHODS else method


def make(cfg, networks, capacity: int) -> Guidance:
    """The ``lfd.method`` of ``cfg`` (an ``LfDConfig``)."""
    return METHODS[cfg.method](cfg, networks, capacity)


__all__ = ["METHODS", "AuxBatch", "DemoFrames", "EpochContext", "Guidance", "label", "make",
           "register", "validate"]  # fmt: skip

"""Demonstration guidance methods, keyed by ``lfd.method``: kmeans (the paper's), bc_init, dapg,
bc_aux. A method is a ``parts.Guidance``; most are a ``parts.Composition`` of a selection, a
weight and an update form (``parts``)."""

from demoppo_jax import config as _config
from demoppo_jax.guidance.base import AuxBatch, DemoFrames, EpochContext
from demoppo_jax.guidance.bc import BCAux, BCInit
from demoppo_jax.guidance.dapg import DAPG
from demoppo_jax.guidance.kmeans import KMeansGuidance
from demoppo_jax.guidance.parts import (
    Composition,
    Guidance,
    Selected,
    Selection,
    UpdateForm,
    Weight,
    form,
    selection,
    weight,
)

METHODS: dict[str, type[Guidance]] = {}


def register(cls: type[Guidance]) -> type[Guidance]:
    """Adds a method to the registry under ``cls.name`` (usable as a class decorator): from then
    on ``lfd.method=<name>`` trains it, from Python or the CLI, with its ``config_class``'s
    settings (``lfd.<field>``). A name taken by another class is refused."""
    name = getattr(cls, "name", None)
    if not (isinstance(cls, type) and issubclass(cls, Guidance)) or not isinstance(name, str):
        raise TypeError(f"{cls!r}: a guidance method is a Guidance subclass with a str name")
    if METHODS.get(name, cls) is not cls:
        raise ValueError(f"lfd.method {name!r} is already registered ({METHODS[name].__name__})")
    if not issubclass(cls.config_class, _config.LfDConfig):
        raise TypeError(f"{cls.__name__}.config_class must subclass LfDConfig")
    METHODS[name] = cls
    if cls.config_class is not _config.LfDConfig:
        _config.LFD_CONFIGS[name] = cls.config_class
    return cls


def unregister(name: str) -> None:
    """Removes ``lfd.method=name`` (and its config class) from the registry."""
    METHODS.pop(name, None)
    _config.LFD_CONFIGS.pop(name, None)


for _cls in (KMeansGuidance, BCInit, DAPG, BCAux):
    register(_cls)


def validate(config) -> None:
    """A ``TrainConfig``'s guidance settings against the registry: ``ConfigError`` naming the bad
    value and the registered methods (``make_train`` and the CLI call it before compiling)."""
    method = config.lfd.method
    if method not in METHODS:
        raise _config.ConfigError(f"lfd.method must be one of {', '.join(METHODS)}; got {method!r}")
    want = METHODS[method].config_class
    if not isinstance(config.lfd, want):
        raise _config.ConfigError(
            f"lfd.method={method} takes its settings as {want.__name__} (lfd={want.__name__}"
            f"(...)); got {type(config.lfd).__name__}"
        )


def label(method: str) -> str:
    """How tables, curves and the run log name ``lfd.method`` (its name when unregistered)."""
    return METHODS[method].label if method in METHODS else method


def make(cfg, networks, capacity: int, values_of=None) -> Guidance:
    """The ``lfd.method`` of ``cfg`` (an ``LfDConfig``); ``values_of(key)``: the values a
    setting takes over the runs (static)."""
    return METHODS[cfg.method](cfg, networks, capacity, values_of)


__all__ = ["METHODS", "AuxBatch", "Composition", "DemoFrames", "EpochContext", "Guidance",
           "Selected", "Selection", "UpdateForm", "Weight", "form", "label", "make", "register",
           "selection", "unregister", "validate", "weight"]  # fmt: skip

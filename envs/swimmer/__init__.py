"""Gym/Brax 3-link Swimmer on the MJX backend, registered as ``"swimmer"``."""

from __future__ import annotations

from typing import Any

from demoppo_jax.envs.registry import register
from demoppo_jax.envs.swimmer.swimmer import XML_PATH, Swimmer, default_config, load_mj_model


def factory(**cfg: Any) -> Swimmer:
    return Swimmer(**cfg)


register(
    "swimmer",
    factory,
    default_config,
    description="Gym/Brax 3-link Swimmer in a viscous fluid (MJX backend)",
)

__all__ = ["XML_PATH", "Swimmer", "default_config", "factory", "load_mj_model"]

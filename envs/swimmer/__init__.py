"""Gym/Brax 3-link Swimmer on the MJX backend, registered as ``"swimmer"``."""

from __future__ import annotations

from typing import Any

from envs.registry import register
from envs.swimmer.swimmer import XML_PATH, Swimmer, load_mj_model


def default_config() -> dict[str, Any]:
    """A fresh dict: ``episode_length`` plus every ``Swimmer`` constructor kwarg."""
    return {
        "episode_length": 1000,  # steps before truncation (Gym's Swimmer time limit)
        "forward_reward_weight": 1.0,  # weight of the torso's x velocity (Gym/Brax: 1.0)
        "ctrl_cost_weight": 1e-4,  # weight of the sum(action**2) penalty (Gym/Brax: 1e-4)
        "reset_noise_scale": 0.1,  # qpos/qvel reset noise U(-s, s) (Gym/Brax: 0.1)
        "exclude_current_positions_from_observation": True,  # drop torso x, y: 8-dim obs
        "n_frames": 4,  # physics steps (dt 0.01) per env step: env dt 0.04 as in Gym/Brax
    }


def factory(**cfg: Any) -> Swimmer:
    return Swimmer(**cfg)


register(
    "swimmer",
    factory,
    default_config,
    description="Gym/Brax 3-link Swimmer in a viscous fluid (MJX backend)",
)

__all__ = ["XML_PATH", "Swimmer", "default_config", "factory", "load_mj_model"]

"""JAKA Zu 7 (6-DoF cobot) press-the-button task on MJX, registered as ``jaka``.

``envs.make("jaka", **overrides)`` builds :class:`envs.jaka.press_button.JakaPressButton`;
``envs.jaka.default_config()`` lists every tunable with a comment.
"""

from demoppo_jax.envs.jaka.press_button import (
    JakaPressButton,
    default_config,
    factory,
    reward_terms,
    segment_distance,
)
from demoppo_jax.envs.jaka.scripted import make_policy as scripted_policy
from demoppo_jax.envs.registry import register

register(
    "jaka",
    factory,
    default_config,
    description="JAKA Zu 7: press the button, avoid the obstacle",
    scripted_expert=scripted_policy,
)

__all__ = [
    "JakaPressButton",
    "default_config",
    "factory",
    "reward_terms",
    "scripted_policy",
    "segment_distance",
]

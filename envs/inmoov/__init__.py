"""InMoov humanoid (upper body, 53 position-controlled hinges) on MJX: the ``inmoov`` env.

Importing this package registers ``inmoov`` (reach the tomato with the right index fingertip)::

    import demoppo_jax.envs.inmoov
    from demoppo_jax.envs.registry import make
    env = make("inmoov", episode_length=1000)

See ``envs/inmoov/reach.py`` for the task and ``envs/inmoov/xmls/inmoov.xml`` for the model.
"""

from demoppo_jax.envs.inmoov.reach import InMoovReach, default_config
from demoppo_jax.envs.registry import register


def factory(**cfg) -> InMoovReach:
    """Builds the env from a config of ``default_config()`` minus ``episode_length``."""
    return InMoovReach(**cfg)


register(
    "inmoov",
    factory,
    default_config,
    description="InMoov: reach the tomato with the right index fingertip",
)

__all__ = ["InMoovReach", "default_config", "factory"]

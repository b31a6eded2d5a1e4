"""Environment registry: ``envs.make(name, **overrides)``, ``envs.names()``.

Importing this package registers every environment shipped with demoppo-jax.
"""

import demoppo_jax  # noqa: F401,E402  (imports MJX without its optional-backend messages)
from demoppo_jax.envs import brax_envs as _brax_envs  # noqa: F401,E402  (registers ant/hopper/humanoid)
from demoppo_jax.envs import inmoov as _inmoov  # noqa: F401,E402
from demoppo_jax.envs import jaka as _jaka  # noqa: F401,E402
from demoppo_jax.envs import probe as _probe  # noqa: F401,E402
from demoppo_jax.envs import swimmer as _swimmer  # noqa: F401,E402
from demoppo_jax.envs.registry import default_config, make, names, register, resolve_config, spec
from demoppo_jax.envs.wrappers import TrainingEnv, compiler_options, env_jit

__all__ = [
    "TrainingEnv", "compiler_options", "env_jit", "default_config", "make", "names", "register",
    "resolve_config", "spec",
]  # fmt: skip

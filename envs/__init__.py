"""Environment registry: ``envs.make(name, **overrides)``, ``envs.names()``.

Importing this package registers every environment shipped with demoppo-jax.
"""

import demoppo_jax  # noqa: F401,E402  (imports MJX without its optional-backend messages)
from envs import brax_envs as _brax_envs  # noqa: F401,E402  (registers ant/hopper/humanoid)
from envs import inmoov as _inmoov  # noqa: F401,E402
from envs import jaka as _jaka  # noqa: F401,E402
from envs import probe as _probe  # noqa: F401,E402
from envs import swimmer as _swimmer  # noqa: F401,E402
from envs.registry import default_config, make, names, register, resolve_config, spec
from envs.wrappers import TrainingEnv

__all__ = ["TrainingEnv", "default_config", "make", "names", "register", "resolve_config", "spec"]

"""demoppo-jax: end-to-end jitted PPO guided by expert demonstrations."""

import os as _os
import warnings as _warnings

__version__ = "0.1.0"

# A wheel installs the checkout's envs/ and experiments/ as demoppo_jax.envs and
# demoppo_jax.experiments (pyproject.toml). Run from a checkout on PYTHONPATH alone, they sit
# beside this package: make them importable by the same names.
_ROOT = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if not _os.path.isdir(_os.path.join(__path__[0], "envs")) and _os.path.isfile(
    _os.path.join(_ROOT, "envs", "__init__.py")
):
    __path__.append(_ROOT)


def _import_mjx_quietly() -> None:
    """MJX prints "Failed to import warp" twice when its optional Warp backend is absent (we
    use the JAX backend): import it once with that stdout swallowed."""
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        import mujoco.mjx  # noqa: F401


_import_mjx_quietly()
# Brax warns at every MJCF load that its own pipelines are unmaintained (we step MJX): two lines
# before nearly every message, an error's too
_warnings.filterwarnings("ignore", message="Brax System, piplines and environments are not "
                         "actively being maintained", category=UserWarning)  # fmt: skip

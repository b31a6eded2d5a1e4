"""demoppo-jax: end-to-end jitted PPO guided by K-means-selected expert demonstrations."""

__version__ = "0.1.0"


def _import_mjx_quietly() -> None:
    """MJX prints "Failed to import warp" twice when its optional Warp backend is absent (we
    use the JAX backend): import it once with that stdout swallowed."""
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        import mujoco.mjx  # noqa: F401


_import_mjx_quietly()

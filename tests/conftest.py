"""Shared helpers for the algorithm tests (pure-JAX probe envs only)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import pytest

from demoppo_jax.guidance import DemoFrames


def _cheap_flags() -> str:
    """The trainer's cheap CPU options as XLA_FLAGS, less those this XLA lacks (an unknown flag
    aborts the process). Asked in a subprocess, since a backend reads XLA_FLAGS only as it
    starts."""
    code = (
        "import json; from demoppo_jax.envs.wrappers import known_options; "
        "from demoppo_jax.train import CHEAP_CPU_COMPILE; "
        "print(json.dumps(known_options(CHEAP_CPU_COMPILE)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=dict(os.environ, JAX_PLATFORMS="cpu"),
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    options = json.loads(out.strip().splitlines()[-1])
    return " ".join(f"--{k}={str(v).lower()}" for k, v in options.items())


# The tests compile far more than they run: every program here (and in the subprocesses the
# tests start, which inherit the flags) compiles with the trainer's cheap CPU options. Set
# before any backend starts; the caller's own XLA_FLAGS come last, so they win. Once per suite:
# xdist workers inherit both variables.
if "DEMOPPO_TEST_CHEAP_FLAGS" not in os.environ:
    _FLAGS = os.environ["DEMOPPO_TEST_CHEAP_FLAGS"] = _cheap_flags()
    os.environ["XLA_FLAGS"] = f"{_FLAGS} {os.environ.get('XLA_FLAGS', '')}".strip()


def make_reach_demos(n: int = 256, size: int = 2, seed: int = 0) -> DemoFrames:
    """Optimal probe_reach demonstrations: obs = target ~ U[-0.8, 0.8]^size, action = obs
    (the optimal action), reward 1, next_obs another random target, never terminal."""
    k_obs, k_next = jax.random.split(jax.random.PRNGKey(seed))
    obs = jax.random.uniform(k_obs, (n, size), minval=-0.8, maxval=0.8)
    return DemoFrames(
        obs=obs,
        next_obs=jax.random.uniform(k_next, (n, size), minval=-0.8, maxval=0.8),
        action=obs,
        reward=jnp.ones((n,)),
        terminated=jnp.zeros((n,)),
    )


@pytest.fixture(scope="session")
def reach_demos_factory():
    """``make_reach_demos`` as a fixture (test modules do not import conftest)."""
    return make_reach_demos


@pytest.fixture(scope="session")
def reach_demos() -> DemoFrames:
    return make_reach_demos()


@pytest.fixture(scope="session")
def cross_program() -> dict:
    """``assert_allclose`` tolerances for one computation compiled as two programs: equal bit for
    bit on XLA:CPU; on a GPU the two programs' fusions round differently (about 1e-7 relative)."""
    return dict(rtol=0, atol=0) if jax.default_backend() == "cpu" else dict(rtol=1e-5, atol=1e-7)


@pytest.fixture(scope="session")
def two_cpu_devices_env() -> dict:
    """The environment of a subprocess that sees 2 forced host CPU devices (and the suite's
    XLA_FLAGS)."""
    flags = f"{os.environ['XLA_FLAGS']} --xla_force_host_platform_device_count=2"
    return dict(os.environ, XLA_FLAGS=flags, JAX_PLATFORMS="cpu")


@pytest.fixture(scope="module", autouse=True)
def _compile_caches_as_found(request):
    """No test module leaves JAX's persistent cache or the stored executables on for the next
    one (its compiles would be cache hits, and compile counts would depend on file order)."""
    from jax.experimental.compilation_cache import compilation_cache as cc

    from demoppo_jax import executables

    keys = ("jax_compilation_cache_dir", "jax_enable_compilation_cache")
    before = {k: getattr(jax.config, k) for k in keys}, executables.directory()
    yield
    after = {k: getattr(jax.config, k) for k in keys}, executables.directory()
    if after != before:
        request.node.warn(pytest.PytestWarning(f"compile caches left as {after}, were {before}"))
        for k, v in before[0].items():
            jax.config.update(k, v)
        executables.use(before[1])
        cc.reset_cache()

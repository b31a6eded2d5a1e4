"""Stored executables (demoppo_jax.executables): loaded across processes, keyed safely, and a
bad file is replaced, never trusted (tiny programs, CPU)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from demoppo_jax import executables


@pytest.fixture
def store(tmp_path):
    old = executables.directory()
    executables.use(tmp_path / "exe")
    yield tmp_path / "exe"
    executables.use(old)


def _files(d):
    return sorted(p.name for p in d.glob("*.pkl")) if d.exists() else []


def test_a_stored_program_is_loaded_and_gives_the_same_result(store):
    f = executables.Stored(jax.jit(lambda x: jnp.cumsum(x) * 2), "t", "fp")
    x = jnp.arange(5.0)
    first = f(x)
    assert _files(store) and executables.COUNTS["stored"] >= 1
    g = executables.Stored(jax.jit(lambda x: jnp.cumsum(x) * 2), "t", "fp")  # a new process's
    loaded = executables.COUNTS["loaded"]
    np.testing.assert_array_equal(g(x), first)
    assert executables.COUNTS["loaded"] == loaded + 1
    # another fingerprint, shape or dtype is another program: never the stored one
    h = executables.Stored(jax.jit(lambda x: jnp.cumsum(x) * 3), "t", "other")
    np.testing.assert_array_equal(h(x), jnp.cumsum(x) * 3)
    np.testing.assert_array_equal(g(jnp.arange(3)), jnp.cumsum(jnp.arange(3)) * 2)
    assert len(_files(store)) == 3 and g._cache_size() == 2  # one program per signature


def test_output_shapes_come_from_the_stored_program(store):
    fn = lambda x: {"a": x * 2, "n": jnp.sum(x > 0)}  # noqa: E731
    f = executables.Stored(jax.jit(fn), "t", "shapes")
    x = jnp.arange(4.0)
    assert f.out_shapes(x) is None  # nothing stored yet: the caller traces
    f(x)
    g = executables.Stored(jax.jit(fn), "t", "shapes")
    out = g.out_shapes(x)
    assert jax.tree.structure(out) == jax.tree.structure(jax.eval_shape(fn, x))
    assert [(a.shape, a.dtype, a.sharding) for a in jax.tree.leaves(out)] == [
        (b.shape, b.dtype, None) for b in jax.tree.leaves(jax.eval_shape(fn, x))
    ]


def test_a_corrupt_file_is_replaced_not_used(store):
    f = executables.Stored(jax.jit(lambda x: x + 1), "t", "fp")
    f(jnp.ones(2))
    (path,) = store.glob("*.pkl")
    path.write_bytes(b"not an executable")
    g = executables.Stored(jax.jit(lambda x: x + 1), "t", "fp")
    with pytest.warns(UserWarning, match="ignoring the stored executable"):
        np.testing.assert_array_equal(g(jnp.ones(2)), 2.0)
    h = executables.Stored(jax.jit(lambda x: x + 1), "t", "fp")
    np.testing.assert_array_equal(h(jnp.ones(2)), 2.0)  # the rewritten file loads cleanly


def test_tracers_and_an_off_store_go_to_the_jitted_function(store):
    f = executables.Stored(jax.jit(lambda x: x * 2), "t", "fp")
    assert jax.jit(lambda x: f(x) + 1)(jnp.ones(2))[0] == 3.0  # traced inside another jit
    assert jax.eval_shape(f, jnp.ones(2)).shape == (2,)
    assert not _files(store)
    executables.use(None)
    assert f(jnp.ones(2))[0] == 2.0 and not _files(store)


def test_the_tree_key_has_no_object_addresses():
    """MJX keeps numpy arrays as static pytree data; their repr carries an address that
    differs between processes (and between equal states), the key must not."""

    class Static:
        def __init__(self, a):
            self.a = a

    a = executables._canonical(("x", Static(np.arange(3)), {"k": np.int64(2)}))
    b = executables._canonical(("x", Static(np.arange(3)), {"k": np.int64(2)}))
    assert a == b and "0x" not in a
    assert a != executables._canonical(("x", Static(np.arange(4)), {"k": np.int64(2)}))


SCRIPT = textwrap.dedent("""
    import sys, jax, jax.numpy as jnp
    from demoppo_jax import executables
    store, cache = sys.argv[1], sys.argv[2]
    if cache != "-":
        jax.config.update("jax_compilation_cache_dir", cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    executables.use(store)
    def f(x):  # LAPACK (Cholesky) and fusions: what a loaded MJX program needs
        a = x @ x.T + 4 * jnp.eye(4)
        return jnp.linalg.cholesky(a).sum() + jnp.concatenate([jnp.arange(3.0), x[0]]).max()
    out = executables.Stored(jax.jit(f), "t", "fp")(jnp.ones((4, 4)))
    print(float(out), executables.COUNTS["loaded"], executables.COUNTS["stored"])
""")


def test_loaded_in_another_process_with_and_after_the_jax_cache(tmp_path):
    """Across processes: LAPACK custom calls run after a load (they crashed before the kernels
    were bound), and a program JAX's own cache already holds is compiled afresh before it is
    stored (one from that cache serialises without its kernels)."""
    store, cache = str(tmp_path / "exe"), str(tmp_path / "xla")

    def run(c):
        cmd = [sys.executable, "-c", SCRIPT, store, c]
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        value, loaded, stored = out.stdout.split()
        return round(float(value), 4), int(loaded), int(stored)

    v, loaded, stored = run(cache)
    assert (loaded, stored) == (0, 1)
    assert run("-") == (v, 1, 0)
    for p in (tmp_path / "exe").glob("*.pkl"):
        p.unlink()  # JAX's cache still has the program
    assert run(cache) == (v, 0, 1)
    assert run(cache) == (v, 1, 0)


class _Compiles:
    """XLA compiles of programs named ``name`` while in the block (jax.monitoring)."""

    def __init__(self, name: str):
        self.name, self.n = name, 0
        jax.monitoring.register_event_duration_secs_listener(self._on)

    def _on(self, event, _seconds, fun_name="", **_kw):
        if event == "/jax/core/compile/backend_compile_duration" and self.name in fun_name:
            self.n += 1


@pytest.mark.parametrize("stored", [False, True])
def test_compiled_ahead_in_a_thread_the_call_compiles_nothing(tmp_path, stored):
    """``compile_ahead`` lowers here and compiles in a thread, from abstract arguments; the call
    with arrays of those shapes waits for it and compiles nothing, with the store off (JAX's
    in-memory caches) and on (the stored program, written once)."""
    old = executables.directory()
    executables.use(tmp_path / "exe" if stored else None)
    try:

        def ahead_fn(x, y):
            return jnp.cumsum(x) * y["s"]

        f = executables.Stored(jax.jit(ahead_fn), "ahead", f"fp-{stored}")
        x, y = jnp.arange(6.0), {"s": jnp.float32(3.0)}
        compiles = _Compiles("ahead_fn")
        t = f.compile_ahead(*jax.tree.map(lambda a: jax.ShapeDtypeStruct(a.shape, a.dtype), (x, y)))
        assert t is not None
        out = f(x, y)  # waits for the thread
        assert not t.is_alive() and compiles.n == 1
        np.testing.assert_array_equal(out, jnp.cumsum(x) * 3.0)
        f(x, y)
        assert compiles.n == 1 and f._cache_size() == 1
        if stored:
            assert len(_files(tmp_path / "exe")) == 1
            g = executables.Stored(jax.jit(ahead_fn), "ahead", f"fp-{stored}")
            assert g.compile_ahead(x, y) is None  # stored: its call loads it
    finally:
        executables.use(old)

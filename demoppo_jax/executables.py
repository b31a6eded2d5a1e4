"""Compiled programs kept on disk, so that a second start skips tracing, lowering and compiling.

JAX's persistent compilation cache (``compilation_cache_dir``) removes XLA's compile, but its key
is the lowered program, so a resumed run still traces and lowers its chunk (seconds on a CPU).
Here the compiled executable itself is stored (``jax.experimental.serialize_executable``) under a
key made of everything the traced program depends on: the caller's fingerprint (the trainer's
config and env), the arguments' tree structure, shapes and dtypes, this package's source files
(``demoppo_jax`` and its envs, model files included), the versions of jax, jaxlib, mujoco, brax,
flax and optax, the backend and devices, JAX's config and ``XLA_FLAGS``. Any change is a miss,
which only costs the compile. ``use(None)`` (``compilation_cache_dir=null``) turns it off.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import re
import threading
import warnings
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

import jax
import numpy as np

_DIR: Path | None = None
COUNTS = {"loaded": 0, "stored": 0}  # this process's executables read from / written to disk
_COUNTING = threading.Lock()  # COUNTS may grow in threads (compile_ahead)
_PACKAGES = ("jax", "jaxlib", "mujoco", "mujoco-mjx", "brax", "flax", "optax")
_IGNORED_CONFIG = ("cache", "log", "dump", "traceback", "pprint", "explain")


def use(directory: str | Path | None) -> None:
    """Stores executables in ``directory`` (created on first write); None: off."""
    global _DIR
    _DIR = None if directory is None else Path(directory)


def directory() -> Path | None:
    return _DIR


def _version(pkg: str) -> str:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "-"


_ENVIRONMENT: str | None = None


def _environment() -> str:
    """The part of the key shared by every program of this process (computed once)."""
    global _ENVIRONMENT
    if _ENVIRONMENT is None:
        from demoppo_jax import envs

        h = hashlib.sha256()
        for root in (Path(__file__).parent, Path(envs.__file__).parent):
            for f in sorted(root.rglob("*")):
                if f.is_file() and "__pycache__" not in f.parts:
                    h.update(str(f.relative_to(root)).encode() + f.read_bytes())
        config = {k: v for k, v in jax.config.values.items()
                  if not any(w in k for w in _IGNORED_CONFIG)}  # fmt: skip
        devices = [(d.platform, d.device_kind) for d in jax.devices()]
        backend = jax.devices()[0].client.platform_version
        parts = [h.hexdigest(), [(p, _version(p)) for p in _PACKAGES], devices, backend,
                 sorted(config.items()), os.environ.get("XLA_FLAGS", "")]  # fmt: skip
        _ENVIRONMENT = repr(parts)
    return _ENVIRONMENT


def _canonical(obj) -> str:
    """A repr of a pytree node's static data that is the same in every process (no object
    addresses: arrays by dtype, shape and a hash of their bytes; objects by their fields)."""
    if isinstance(obj, (str, bytes, int, float, bool, complex, type(None))):
        return repr(obj)
    if isinstance(obj, type):
        return f"{obj.__module__}.{obj.__qualname__}"
    if isinstance(obj, (tuple, list)):
        return f"{type(obj).__name__}({','.join(_canonical(x) for x in obj)})"
    if isinstance(obj, dict):
        return "{" + ",".join(f"{_canonical(k)}:{_canonical(v)}" for k, v in obj.items()) + "}"
    if isinstance(obj, (np.ndarray, np.generic)):
        a = np.asarray(obj)
        return f"nd({a.dtype},{a.shape},{hashlib.sha256(a.tobytes()).hexdigest()[:16]})"
    fields = getattr(obj, "__dict__", None)
    if fields is None and hasattr(obj, "__slots__"):
        fields = {k: getattr(obj, k) for k in obj.__slots__ if hasattr(obj, k)}
    if fields is not None:
        return f"{_canonical(type(obj))}{_canonical(fields)}"
    return re.sub(r" at 0x[0-9a-f]+", "", repr(obj))


def _tree(treedef) -> str:
    if treedef.num_nodes == 1 and treedef.num_leaves == 1:
        return "*"
    data = treedef.node_data()
    kids = ",".join(_tree(c) for c in treedef.children())
    return f"{_canonical(data)}[{kids}]"


def _signature(args) -> str | None:
    """Tree structure, shapes and dtypes of ``args``; None when any leaf is a tracer."""
    leaves, tree = jax.tree.flatten(args)
    avals = []
    for x in leaves:
        if isinstance(x, jax.core.Tracer):
            return None
        a = x if isinstance(x, jax.ShapeDtypeStruct) else jax.typeof(x)
        avals.append((a.shape, str(a.dtype), getattr(a, "weak_type", False)))
    return repr((_tree(tree), avals))


def _prepare_load() -> bool:
    """Before running a deserialised CPU program: bind the LAPACK kernels its custom calls use
    (JAX does it while lowering a linalg op; a loaded program is not lowered, and would crash
    in MJX's solver). False where that cannot be done: the program is compiled instead."""
    if jax.default_backend() != "cpu":
        return True
    try:
        from jax._src.lax import linalg

        linalg.initialize_lapack()  # what jax.export does before running a deserialised module
    except (ImportError, AttributeError):
        return False
    return True


_AFRESH = threading.local()  # .on: this thread compiles without JAX's persistent cache


def _bypass_cache_in_afresh_threads() -> bool:
    """Makes JAX's persistent cache look unused to a thread inside ``_compile_afresh`` only,
    other threads' compiles reading and writing it as before (JAX asks
    ``compilation_cache.is_cache_used`` for every compile). False where this JAX lacks it."""
    try:
        from jax._src import compilation_cache as jcc
    except ImportError:
        return False
    used = getattr(jcc, "is_cache_used", None)
    if used is None:
        return False
    if not getattr(used, "bypassed_in_afresh", False):

        def is_cache_used(backend):
            return False if getattr(_AFRESH, "on", False) else used(backend)

        is_cache_used.bypassed_in_afresh = True
        jcc.is_cache_used = is_cache_used
    return True


_GLOBAL_AFRESH = threading.Lock()  # where the bypass is missing: one compile afresh at a time


def _compile_afresh(lowered):
    """Compiles without JAX's persistent cache: a CPU executable that came from that cache
    serialises without its kernels (loading it fails: "Function ..._fusion not found"). Only
    this thread's compile skips the cache (programs may compile in threads, ``compile_ahead``)."""
    from jax.extend.backend import clear_in_memory_compilation_cache

    # this process may already hold the program from that cache (an earlier compile of the
    # same lowering): skip JAX's in-memory copies too ({} options: not the lowering's own)
    if _bypass_cache_in_afresh_threads():
        _AFRESH.on = True
        try:
            clear_in_memory_compilation_cache()
            return lowered.compile(compiler_options={})
        finally:
            _AFRESH.on = False
    from jax.experimental.compilation_cache import compilation_cache as cc

    with _GLOBAL_AFRESH:
        was = jax.config.jax_enable_compilation_cache
        jax.config.update("jax_enable_compilation_cache", False)
        cc.reset_cache()  # the cache decides once whether it is used; make it look again
        clear_in_memory_compilation_cache()
        try:
            return lowered.compile(compiler_options={})
        finally:
            jax.config.update("jax_enable_compilation_cache", was)
            cc.reset_cache()


class Stored:
    """A jitted function whose compiled programs are read from / written to ``directory()``.

    Calls with tracers (``jax.eval_shape``, an enclosing ``jit``) go to ``nested`` (the same
    function jitted without top-level-only settings such as ``compiler_options``; default
    ``jitted``), calls while the store is off to ``jitted``; ``lower`` is the jitted function's;
    ``_cache_size()`` counts both kinds of programs; ``compile_ahead`` compiles one in a thread.
    """

    def __init__(self, jitted: Callable, name: str, fingerprint: str, nested=None):
        self.jitted, self.name, self.fingerprint = jitted, name, fingerprint
        self.nested = jitted if nested is None else nested
        self._compiled: dict[str, Any] = {}
        self._ahead: threading.Thread | None = None

    def compile_ahead(self, *args) -> threading.Thread | None:
        """Lowers here the program for ``args`` (arrays, or ``jax.ShapeDtypeStruct``s standing
        for uncommitted arrays) and starts its XLA compile in a thread, beside this thread's
        work: a call with such arguments waits for it, then runs at once. Returns the thread;
        None when there is nothing to compile (a stored program: its call loads it). An error
        there is left to that call, which compiles as usual."""
        sig = None if _DIR is None else _signature(args)
        if _DIR is not None and (sig is None or sig in self._compiled or self._stored(sig)):
            return None
        self._wait()
        lowered = self.jitted.lower(*args)

        def work():
            try:  # without the store, JAX's in-memory caches keep the compiled program
                compiled = lowered.compile() if sig is None else self._compile(lowered, sig)
            except Exception:  # noqa: BLE001 - the call compiles again and raises it
                return
            if sig is not None:
                self._compiled[sig] = compiled

        self._ahead = threading.Thread(target=work, name=f"compile-{self.name}", daemon=True)
        self._ahead.start()
        return self._ahead

    def _wait(self) -> None:
        ahead, self._ahead = self._ahead, None
        if ahead is not None:
            ahead.join()

    def lower(self, *args, **kwargs):
        return self.jitted.lower(*args, **kwargs)

    def _cache_size(self) -> int:
        """Programs compiled or loaded so far (the jitted function's and the stored ones)."""
        nested = self.nested._cache_size() if self.nested is not self.jitted else 0
        return self.jitted._cache_size() + nested + len(self._compiled)

    def __call__(self, *args):
        if any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(args)):
            return self.nested(*args)
        if self._ahead is not None:
            self._wait()
        program = self._program(args)
        return self.jitted(*args) if program is None else program(*args)

    def out_shapes(self, *args):
        """The outputs' shapes and dtypes (``jax.ShapeDtypeStruct``, no sharding) from the
        stored program for ``args``, without tracing; None when none is stored."""
        if self._ahead is not None:
            self._wait()
        program = self._program(args, compile_missing=False)
        if program is None:
            return None
        return jax.tree.map(lambda a: jax.ShapeDtypeStruct(a.shape, a.dtype), program.out_info)

    def _program(self, args, compile_missing: bool = True):
        """The loaded or compiled program for ``args``; None while the store is off, for
        tracers, and (``compile_missing=False``) when none is stored yet."""
        sig = None if _DIR is None else _signature(args)
        if sig is None:
            return None
        if sig not in self._compiled:
            if not compile_missing and not self._stored(sig):
                return None
            self._compiled[sig] = self._load_or_compile(sig, args)
        return self._compiled[sig]

    def _path(self, sig: str) -> Path:
        key = "\n".join((self.name, self.fingerprint, sig, _environment()))
        return _DIR / f"{self.name}-{hashlib.sha256(key.encode()).hexdigest()[:32]}.pkl"

    def _stored(self, sig: str) -> bool:
        return self._path(sig).exists() and _prepare_load()

    def _load_or_compile(self, sig: str, args):
        from jax.experimental import serialize_executable as se

        path = self._path(sig)
        if self._stored(sig):
            try:
                with open(path, "rb") as f:
                    compiled = se.deserialize_and_load(*pickle.load(f))
                COUNTS["loaded"] += 1
                return compiled
            except Exception as e:  # a corrupt or foreign file: compile afresh, replace it
                warnings.warn(f"ignoring the stored executable {path}: {e!r}", stacklevel=3)
        return self._compile(self.jitted.lower(*args), sig)

    def _compile(self, lowered, sig: str):
        """Compiles ``lowered`` and stores the executable (where it can be)."""
        from jax.experimental import serialize_executable as se

        if "callback" in lowered.as_text():  # a host callback's Python function is not stored
            return lowered.compile()
        compiled = _compile_afresh(lowered)
        try:
            blob = pickle.dumps(se.serialize(compiled))
        except Exception:  # this program cannot be serialised: it is compiled each start
            return compiled
        path = self._path(sig)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_bytes(blob)
            os.replace(tmp, path)
            with _COUNTING:
                COUNTS["stored"] += 1
        except OSError as e:
            warnings.warn(f"could not store the executable {path}: {e}", stacklevel=4)
        return compiled

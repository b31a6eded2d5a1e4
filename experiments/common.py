"""Shared CLI helpers: clean error exits, precision setup, demo loading."""

from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path

import jax

from demoppo_jax.config import TrainConfig


class UserError(Exception):
    """A problem with the user's input: printed as one line, exit status 2."""


def fail(msg: str, code: int = 2) -> None:
    print(f"error: {msg}", file=sys.stderr)
    raise SystemExit(code)


def run_compose_app(config_name: str, fn, argv: list[str] | None = None):
    """Composes ``conf/<config_name>.yaml`` with ``argv`` overrides and calls ``fn(cfg)``.

    User errors and Hydra override errors become one-line messages with exit status 2.
    """
    from hydra import compose, initialize_config_dir

    conf_dir = Path(__file__).parent / "conf"
    argv = sys.argv[1:] if argv is None else argv
    try:
        with initialize_config_dir(config_dir=str(conf_dir.absolute()), version_base="1.3"):
            try:
                cfg = compose(config_name, overrides=argv)
            except Exception as e:
                if type(e).__module__.startswith(("hydra", "omegaconf")):
                    msg = _unknown_key(config_name, argv, e) or hydra_error_line(e)
                    raise UserError(msg) from None
                raise
            _check_added_keys(config_name, argv)
            return fn(cfg)
    except UserError as e:
        fail(str(e))


def _key_of(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def _compose(config_name: str, argv: list[str]):
    from hydra import compose

    return compose(config_name, overrides=argv)


def _valid_keys(base, key: str) -> tuple[str, list[str] | None]:
    """(the nearest ancestor of ``key`` in the composed config ``base``, the keys it holds;
    None: a free-form dict, empty by default, that takes any key)."""
    from omegaconf import DictConfig, OmegaConf

    parts = key.split(".")[:-1]
    while parts and not isinstance(OmegaConf.select(base, ".".join(parts)), DictConfig):
        parts.pop()
    parent = ".".join(parts)
    node = OmegaConf.select(base, parent) if parent else base
    if len(node) == 0:
        return parent, None
    return parent, [k for k in node.keys() if k != "hydra"]


def _unknown_msg(key: str, parent: str, valid: list[str]) -> str:
    where = f"valid {parent} keys" if parent else "valid keys"
    return f"unknown key {key}; {where}: {', '.join(str(k) for k in valid)}"


def _unknown_key(config_name: str, argv: list[str], e: Exception) -> str | None:
    """``key=v`` for a key the config lacks: Hydra advises ``+key=v``, which would add it
    unread; name the keys that exist instead."""
    text = str(e)
    if "Could not override '" not in text or "use +" not in text:
        return None
    key = text.split("Could not override '", 1)[1].split("'", 1)[0]
    rest = [o for o in argv if _key_of(o) != key]
    parent, valid = _valid_keys(_compose(config_name, rest), key)
    return _unknown_msg(key, parent, valid) if valid else None


def _check_added_keys(config_name: str, argv: list[str]) -> None:
    """``+key=v`` may add a key only inside a free-form (empty by default) dict such as
    ``env.overrides``: elsewhere the key would be added and never read."""
    added = [_key_of(o) for o in argv if o.startswith("+") and not _key_of(o).startswith("hydra")]
    if not added:
        return
    # composed once, without the additions: the defaults decide what is free-form
    base = _compose(config_name, [o for o in argv if not o.startswith("+")])
    for key in added:
        parent, valid = _valid_keys(base, key)
        if valid is None:
            continue
        child = key[len(parent) + 1 :].split(".")[0] if parent else key.split(".")[0]
        if child not in valid:
            raise UserError(_unknown_msg(key, parent, valid))


def hydra_error_line(e: Exception) -> str:
    """One line for a Hydra/OmegaConf composition error: what was wrong and what is allowed."""
    text = "\n".join(str(x) for x in (e, e.__cause__) if x is not None)
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    msg = lines[0].rstrip(".") if lines else type(e).__name__
    if "Available options" in text:  # a missing group option: Hydra lists them, tab-indented
        block = text.split("Available options", 1)[1].split("Config search path")[0]
        options = [ln.strip() for ln in block.splitlines() if ln.startswith("\t")]
        options = [o for o in options if not o.startswith("_")]  # internal (env/_schema)
        return f"{msg}; valid: {', '.join(options)}"
    key = next((ln for ln in lines if ln.startswith("Key '") and " not in '" in ln), None)
    if key:  # an unknown key of a structured group: name the group's keys
        from demoppo_jax.experiments import schema

        name = key.split(" not in '")[1].rstrip("'")
        node = getattr(schema, name, None)
        valid = [f.name for f in dataclasses.fields(node)] if dataclasses.is_dataclass(node) else []
        return f"{msg}: {key}" + (f"; valid: {', '.join(valid)}" if valid else "")
    cause = [
        ln
        for ln in lines[1:]
        if not ln.startswith(("full_key", "object_type", "reference_type", "Set the environment"))
    ]
    return f"{msg}: {cause[0]}" if cause else msg


class _PipeSafe:
    """A stdout that survives its reader going away (``| tee log`` ended by the same Ctrl-C).

    On the first failed write or flush, file descriptor 1 is pointed at /dev/null, so the rest of
    the graceful shutdown (checkpoint, metrics, summary) runs and the exit status stays ours.
    """

    def __init__(self, stream):
        self._stream, self._dead = stream, False

    def _guard(self, fn, *args):
        if not self._dead:
            try:
                return fn(*args)
            except (BrokenPipeError, ValueError, OSError):
                self._dead = True
                devnull = os.open(os.devnull, os.O_WRONLY)
                try:
                    os.dup2(devnull, self._stream.fileno())
                except (OSError, ValueError):
                    pass
                os.close(devnull)
        return None

    def write(self, text: str) -> int:
        self._guard(self._stream.write, text)
        return len(text)

    def flush(self) -> None:
        self._guard(self._stream.flush)

    def __getattr__(self, name):
        return getattr(self._stream, name)


def exit_after(entry) -> None:
    """Runs a CLI's ``entry()`` and ends the process with its exit status once its output is
    flushed, without the interpreter's teardown: there a library thread (orbax/tensorstore, XLA)
    calling back into a finalising interpreter can abort a run that finished cleanly (SIGABRT,
    "FATAL: exception not rethrown"). Exceptions other than ``SystemExit`` propagate as usual."""
    import logging

    try:
        entry()
        code = 0
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        if e.code is not None and not isinstance(e.code, int):
            print(e.code, file=sys.stderr)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    logging.shutdown()
    os._exit(code)


def protect_stdout() -> None:
    """Makes ``print``/progress bars harmless once stdout's pipe is closed (CLI entry points)."""
    if not isinstance(sys.stdout, _PipeSafe):
        sys.stdout = _PipeSafe(sys.stdout)


def set_precision(precision: str) -> None:
    """Sets jax_default_matmul_precision (MuJoCo Playground recommends 'highest' for MJX)."""
    allowed = ("highest", "high", "default", "float32", "tensorfloat32", "bfloat16")
    if precision not in allowed:
        raise UserError(f"matmul_precision must be one of {allowed}, got {precision!r}")
    os.environ["JAX_DEFAULT_MATMUL_PRECISION"] = precision
    jax.config.update("jax_default_matmul_precision", precision)


class CacheCounter:
    """What JAX's persistent compilation cache did in this process (``jax.monitoring`` events):
    programs loaded from it, programs written to it, compile seconds saved."""

    EVENTS = {"/jax/compilation_cache/cache_hits": "hits",
              "/jax/compilation_cache/cache_misses": "written"}  # fmt: skip
    SAVED = "/jax/compilation_cache/compile_time_saved_sec"

    def __init__(self):
        self.counts = {"hits": 0, "written": 0, "saved_s": 0.0}
        jax.monitoring.register_event_listener(self._on_event)
        jax.monitoring.register_event_duration_secs_listener(self._on_duration)

    def _on_event(self, event: str, **_kw) -> None:
        if event in self.EVENTS:
            self.counts[self.EVENTS[event]] += 1

    def _on_duration(self, event: str, duration: float, **_kw) -> None:
        if event == self.SAVED:
            self.counts["saved_s"] += duration


_CACHE_COUNTER: CacheCounter | None = None


def use_compilation_cache(path: str | None) -> None:
    """Turns on JAX's persistent compilation cache in ``path`` (``~`` expanded; None: left as
    JAX has it, i.e. off unless ``JAX_COMPILATION_CACHE_DIR`` is set).

    A second start of the same program (a resumed run, another identical run) loads the compiled
    chunk from disk instead of compiling it; ``<path>/executables`` keeps the executables
    themselves, so that such a start also skips tracing (``demoppo_jax.executables``). The
    counts: ``cache_counts()``.
    """
    global _CACHE_COUNTER
    from demoppo_jax import executables

    if path is None:
        executables.use(None)
        return
    d = Path(str(path)).expanduser()
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        err = f"cannot create it ({e})"
    else:
        err = None if os.access(d, os.W_OK | os.X_OK) else "it is not writable"
    if err:
        raise UserError(
            f"compilation_cache_dir={path}: {err}; pass another directory, or "
            "compilation_cache_dir=null to turn the cache off"
        )
    if jax.config.jax_compilation_cache_dir != str(d):
        from jax.experimental.compilation_cache import compilation_cache as cc

        jax.config.update("jax_compilation_cache_dir", str(d))
        cc.reset_cache()  # the cache binds its directory on first use
    executables.use(d / "executables")  # the traced-and-compiled programs themselves
    if _CACHE_COUNTER is None:
        _CACHE_COUNTER = CacheCounter()


def cache_counts() -> dict | None:
    """This process's counts so far: JAX's cache (``hits``, ``written``, ``saved_s``) and the
    stored executables (``executables_loaded``, ``executables_stored``); None when off."""
    from demoppo_jax import executables

    if _CACHE_COUNTER is None or executables.directory() is None:
        return None
    return {**_CACHE_COUNTER.counts,
            **{f"executables_{k}": v for k, v in executables.COUNTS.items()}}  # fmt: skip


def load_demo_frames(config: TrainConfig, env, info: dict | None = None):
    """Loads and validates the LfD dataset for ``config`` (None when LfD is off); ``info`` gets
    the dataset's path, episodes and expert return."""
    if max(config.ratios) <= 0:
        return None
    from demoppo_jax import demos as demos_lib
    from demoppo_jax.guidance.base import frames_from_dataset

    path = Path(config.lfd.demos) if config.lfd.demos else demos_lib.default_path(config.env)
    if not path.exists() and not config.lfd.demos:
        from demoppo_jax.experiments.make_demos import record_from_shipped, shipped_expert

        expert = shipped_expert(config.env)
        if expert is not None:
            print(f"{path} does not exist yet: recording it once, 100 episodes of the shipped "
                  f"expert {expert} (python -m experiments.make_demos env={config.env} "
                  f"expert.checkpoint={expert})", flush=True)  # fmt: skip
            record_from_shipped(config.env, path)
    if not path.exists():
        raise UserError(
            f"lfd.ratio > 0 needs demonstrations but {path} does not exist; make them with "
            f"`python -m experiments.make_demos env={config.env}` or pass lfd.demos=<file>"
        )
    try:
        ds = demos_lib.load(path, env=config.env, obs_size=env.observation_size,
                            action_size=env.action_size)  # fmt: skip
    except demos_lib.DemoDatasetError as e:
        raise UserError(str(e)) from None
    if info is not None:
        info.update(path=str(path), episodes=ds.meta.get("num_episodes"),
                    expert_return=ds.meta.get("return_mean"))  # fmt: skip
    return frames_from_dataset(ds)

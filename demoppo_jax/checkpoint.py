"""Complete orbax checkpoints: the whole batched ``TrainingState`` + the resolved config.

Layout: ``<run_dir>/checkpoints/<epoch>/{state,config,progress}``. Writes are atomic (orbax
writes a temporary directory and renames it; leftover temporary directories are ignored and
deleted by the next ``Checkpointer``). ``restore`` falls back to an older checkpoint when the newest
is unreadable or incomplete; ``load_policy`` gives a deterministic policy function.

``export_policy`` writes a *policy file pair* (``policy.msgpack`` + ``policy.json``: the policy
parameters, the observation normaliser and the config, a few hundred KB however many envs
trained it); ``load_policy`` accepts either a run directory or such an exported directory.
"""

from __future__ import annotations

import json
import logging
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import orbax.checkpoint as ocp

from demoppo_jax.config import TrainConfig, flatten

log = logging.getLogger(__name__)
CHECKPOINT_DIR = "checkpoints"
TMP_MARK = ".orbax-checkpoint-tmp"  # orbax's name for a checkpoint still being written


class CheckpointError(ValueError):
    """A checkpoint is missing, unreadable or does not belong to this config."""


def _manager(run_dir: Path, keep: int | None = None, create: bool = True):
    opts = ocp.CheckpointManagerOptions(
        max_to_keep=keep, create=create, enable_async_checkpointing=False
    )
    return ocp.CheckpointManager(
        Path(run_dir).absolute() / CHECKPOINT_DIR,
        options=opts,
        item_names=("state", "config", "progress"),
    )


def _to_items(tree) -> dict[str, Any]:
    """Flat {path: leaf} without zero-size leaves (orbax cannot store them; e.g. MJX ``act``)."""
    leaves = jax.tree_util.tree_flatten_with_path(tree)[0]
    return {jax.tree_util.keystr(p): x for p, x in leaves if x.size > 0}


def _restore_targets(abstract) -> dict[str, Any]:
    """``_to_items`` of ``abstract`` with every leaf placed: one without a sharding goes to the
    default device, so a checkpoint saved on another kind of device (a GPU run resumed on a CPU)
    restores instead of failing orbax's topology check."""
    here = jax.sharding.SingleDeviceSharding(jax.devices()[0])
    return {
        k: a if getattr(a, "sharding", None) is not None
        else jax.ShapeDtypeStruct(a.shape, a.dtype, sharding=here)
        for k, a in _to_items(abstract).items()
    }  # fmt: skip


def _from_items(items: dict[str, Any], abstract):
    """Inverse of ``_to_items`` against an abstract tree (zero-size leaves rebuilt empty)."""
    paths, treedef = jax.tree_util.tree_flatten_with_path(abstract)
    leaves = [
        _like_fresh(items[jax.tree_util.keystr(p)], a) if a.size else jnp.zeros(a.shape, a.dtype)
        for p, a in paths
    ]
    return jax.tree_util.tree_unflatten(treedef, leaves)


def _like_fresh(x, abstract_leaf):
    """A restored leaf placed as a freshly initialised one is: orbax commits every array to a
    device, and a committed argument lowers to another program than the fresh state's
    uncommitted one (a resumed run would then miss the persistent compilation cache). Leaves
    with a sharding in ``abstract`` (a device mesh) stay as restored."""
    if getattr(abstract_leaf, "sharding", None) is not None or not isinstance(x, jax.Array):
        return x
    if jnp.issubdtype(x.dtype, jax.dtypes.extended):
        return x
    return jnp.asarray(np.asarray(x))


class Checkpointer:
    """Saves a run's state every chunk, keeping the last ``keep``."""

    def __init__(self, run_dir: str | Path, keep: int = 3):
        # A save killed midway leaves `<step>.orbax-checkpoint-tmp-*`: never finalised, so drop it.
        for tmp in (Path(run_dir) / CHECKPOINT_DIR).glob(f"*{TMP_MARK}*"):
            shutil.rmtree(tmp, ignore_errors=True)
        self._mngr = _manager(Path(run_dir), keep)

    def save(self, step: int, state, config: TrainConfig, progress: dict[str, Any]) -> None:
        saved = self._mngr.save(
            step,
            args=ocp.args.Composite(
                state=ocp.args.StandardSave(_to_items(state)),
                config=ocp.args.JsonSave(config.to_dict()),
                progress=ocp.args.JsonSave(progress),
            ),
        )
        self._mngr.wait_until_finished()
        if not saved:  # orbax skips (returns False) a step <= the newest one on disk
            raise CheckpointError(
                f"checkpoint {step} was not written: {self._mngr.directory} already holds step "
                f"{self._mngr.latest_step()} (move newer checkpoints aside with set_aside first)"
            )

    def close(self) -> None:
        self._mngr.close()


def checkpoint_steps(run_dir: str | Path) -> list[int]:
    """Finalised checkpoint steps, oldest first.

    Only all-digit directory names count: orbax's in-progress ``<step>.orbax-checkpoint-tmp-*``
    directories (left behind by a kill during a save) and ``<step>.unreadable`` ones are ignored.
    """
    d = Path(run_dir) / CHECKPOINT_DIR
    if not d.is_dir():
        return []
    return sorted(int(p.name) for p in d.iterdir() if p.is_dir() and p.name.isdigit())


def _steps(run_dir: str | Path, step: int | None) -> list[int]:
    steps = checkpoint_steps(run_dir)
    if step is None:
        return steps
    if step not in steps:
        where = Path(run_dir) / CHECKPOINT_DIR
        raise CheckpointError(f"no checkpoint {step!r} in {where}; available: {steps or 'none'}")
    return [step]


def set_aside(run_dir: str | Path, newer_than: int) -> list[Path]:
    """Renames every checkpoint newer than step ``newer_than`` to ``<step>.unreadable``.

    Called after ``restore`` fell back to an older checkpoint, so the resumed run can write
    those steps again (orbax refuses to save a step <= the newest one on disk) while the
    unreadable data stays available for inspection.
    """
    out = []
    for s in checkpoint_steps(run_dir):
        if s > newer_than:
            src = Path(run_dir) / CHECKPOINT_DIR / str(s)
            dst = src.with_name(f"{s}.unreadable")
            n = 1
            while dst.exists():
                dst, n = src.with_name(f"{s}.unreadable{n}"), n + 1
            src.rename(dst)
            out.append(dst)
    return out


def read_config(run_dir: str | Path, step: int | None = None) -> TrainConfig:
    """The config saved with a run (newest readable checkpoint unless ``step`` is given)."""
    steps = _steps(run_dir, step)
    if not steps:
        raise CheckpointError(f"no checkpoint found in {Path(run_dir) / CHECKPOINT_DIR}")
    for s in reversed(steps):
        f = Path(run_dir) / CHECKPOINT_DIR / str(s) / "config" / "metadata"
        try:
            return TrainConfig.from_dict(json.loads(f.read_text()))
        except (OSError, ValueError, TypeError) as e:
            log.warning("checkpoint %s/%s has an unreadable config (%s)", run_dir, s, e)
    raise CheckpointError(f"no readable checkpoint in {Path(run_dir) / CHECKPOINT_DIR}")


# TrainConfig keys a resumed run may change: the training computation stays the same
RESUMABLE_CHANGES = ("total_steps", "num_eval_envs")


def config_mismatch(saved: TrainConfig, current: TrainConfig,
                    ignore=RESUMABLE_CHANGES) -> list[str]:  # fmt: skip
    """Keys whose values differ between two configs (flattened, dotted), minus ``ignore``."""
    a = flatten(json.loads(json.dumps(saved.to_dict())))
    b = flatten(json.loads(json.dumps(current.to_dict())))
    return [f"{k}: saved={a.get(k)!r} now={b.get(k)!r}" for k in sorted(set(a) | set(b))
            if k not in ignore and a.get(k) != b.get(k)]  # fmt: skip


# where a method's state lived before ``TrainingState.guidance`` held it: (now, then) prefixes
_LEGACY_KEYS = ((".guidance['separate']", ".dp_opt_state"), (".guidance['bc_loss']", ".bc_loss"))


def _legacy(key: str) -> str:
    for now, then in _LEGACY_KEYS:
        if key.startswith(now):
            return then + key[len(now) :]
    return key


def _restore_step(mngr, step: int, targets: dict):
    """One checkpoint's items; a state saved with the earlier layout of the method's state
    (``_LEGACY_KEYS``) is read under its old names and handed back under the current ones."""

    def read(t):
        return mngr.restore(step, args=ocp.args.Composite(
            state=ocp.args.StandardRestore(t), progress=ocp.args.JsonRestore()))  # fmt: skip

    legacy = {_legacy(k): v for k, v in targets.items()}
    try:
        return read(targets)
    except Exception:
        if legacy.keys() == targets.keys():
            raise
        out = read(legacy)
    back = {_legacy(k): k for k in targets}
    return {"state": {back[k]: v for k, v in out["state"].items()}, "progress": out["progress"]}


def restore(run_dir: str | Path, abstract_state, step: int | None = None,
            warn: Callable[[str], None] | None = None):  # fmt: skip
    """Restores (state, progress, step) from the newest readable checkpoint.

    ``abstract_state`` is a ``jax.eval_shape`` of the batched state (with shardings if any).
    If the newest checkpoint is unreadable or incomplete, older ones are tried; each skipped
    checkpoint is reported through ``warn(message)`` (default: a logged warning).
    """
    run_dir = Path(run_dir)
    warn = warn or log.warning
    steps = _steps(run_dir, step)
    if not steps:
        raise CheckpointError(f"no checkpoint found in {run_dir / CHECKPOINT_DIR}")
    mngr = _manager(run_dir, create=False)
    errors = []
    try:
        for s in reversed(steps):
            try:
                out = _restore_step(mngr, s, _restore_targets(abstract_state))
                return _from_items(out["state"], abstract_state), dict(out["progress"]), s
            except Exception as e:  # noqa: BLE001 - any read failure means "try an older one"
                errors.append(f"step {s}: {type(e).__name__}: {str(e)[:200]}")
                warn(f"checkpoint {s} in {run_dir / CHECKPOINT_DIR} is unreadable or incomplete "
                     f"({type(e).__name__}: {str(e)[:200]}); trying an older one")  # fmt: skip
    finally:
        mngr.close()
    raise CheckpointError(f"no readable checkpoint in {run_dir / CHECKPOINT_DIR}: {errors}")


def write_atomic(path: str | Path, data: bytes | str) -> None:
    """Write-then-rename: a reader or a kill never sees a truncated file."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data.encode() if isinstance(data, str) else data)
    tmp.replace(path)


POLICY_FILE, POLICY_META = "policy.msgpack", "policy.json"
POLICY_FORMAT = "demoppo-policy"


def is_exported_policy(path: str | Path) -> bool:
    return (Path(path) / POLICY_META).is_file()


def export_policy(run_dir: str | Path, out_dir: str | Path, run: int = 0,
                  step: int | None = None) -> Path:  # fmt: skip
    """Writes run ``run``'s policy + normaliser + config to ``out_dir`` (see module doc)."""
    from flax import serialization

    trainer, pp, norm, info = load_policy_params(run_dir, run, step)
    meta = {
        "format": POLICY_FORMAT,
        "format_version": 1,
        "config": trainer.config.to_dict(),
        "run": run,
        "epoch": info["epoch"],
        "train_steps": info["train_steps"],
        "source": str(Path(run_dir).absolute()),
    }
    payload = serialization.to_bytes(jax.device_get({"policy_params": pp, "normalizer": norm}))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / POLICY_FILE, payload)
    write_atomic(out / POLICY_META, json.dumps(meta, indent=2))
    return out


def read_exported_policy(path: str | Path) -> tuple[dict[str, Any], TrainConfig]:
    """(metadata, config) of an exported policy directory; CheckpointError when unusable."""
    f = Path(path) / POLICY_META
    try:
        meta = json.loads(f.read_text())
        if meta.get("format") != POLICY_FORMAT:
            raise ValueError(f"format {meta.get('format')!r}, expected {POLICY_FORMAT!r}")
        return meta, TrainConfig.from_dict(meta["config"])
    except (OSError, ValueError, TypeError, KeyError, AttributeError) as e:
        raise CheckpointError(f"{f} is not a readable exported policy: {e}") from None


def load_policy_params(path: str | Path, run: int = 0, step: int | None = None):
    """(trainer, policy_params, normaliser, info) of one run, from a run directory or an
    exported policy directory. ``info``: ``epoch``, ``train_steps``, and for a run directory
    the whole restored batched ``state``."""
    from flax import serialization

    from demoppo_jax.train import make_train  # local: the trainer is only needed here

    path = Path(path)
    if is_exported_policy(path):
        meta, config = read_exported_policy(path)
        trainer = make_train(_without_lfd(config))
        abstract = jax.eval_shape(trainer.init, jax.random.PRNGKey(0))
        target = {"policy_params": abstract.policy_params, "normalizer": abstract.normalizer}
        try:
            payload = serialization.from_bytes(target, (path / POLICY_FILE).read_bytes())
            same = jax.tree.map(lambda a, b: a.shape == b.shape, target, payload)
            if not all(jax.tree.leaves(same)):
                raise ValueError("parameter shapes do not match the config's networks")
        except (OSError, ValueError, TypeError, KeyError) as e:
            raise CheckpointError(f"{path / POLICY_FILE} is unreadable: {e}") from None
        info = {"epoch": int(meta["epoch"]), "train_steps": int(meta["train_steps"])}
        return trainer, payload["policy_params"], payload["normalizer"], info
    config = read_config(path, step)
    if not (isinstance(run, int) and 0 <= run < config.num_runs):
        raise CheckpointError(f"run={run!r} is out of range: {path} holds {config.num_runs} run(s)")
    trainer = make_train(_without_lfd(config))
    state, _, _ = restore(path, saved_state_shape(config, trainer), step)
    epoch = int(state.epoch[run])
    info = {"epoch": epoch, "train_steps": epoch * config.steps_per_epoch, "state": state}
    pp = jax.tree.map(lambda x: x[run], state.policy_params)
    norm = jax.tree.map(lambda x: x[run], state.normalizer)
    return trainer, pp, norm, info


def load_warm_start(path: str | Path, abstract_state) -> tuple[dict[str, Any], dict[str, Any]]:
    """Networks to start a new run from: ({policy_params, normalizer[, value_params]}, info).

    ``path``: a run directory (its newest checkpoint, run 0: policy, value and normaliser) or an
    exported policy (policy and normaliser; the value starts fresh). ``abstract_state`` is the
    new run's batched state (``jax.eval_shape`` of ``init_runs``); the networks must have its
    shapes (the env, its episode length and the algorithm's settings may differ). Writes nothing.
    """
    _, pp, norm, info = load_policy_params(path)
    params = {"policy_params": pp, "normalizer": norm}
    if "state" in info:
        params["value_params"] = jax.tree.map(lambda x: x[0], info.pop("state").value_params)
    for name, loaded in params.items():
        want_leaves, want_def = jax.tree.flatten(getattr(abstract_state, name))
        got_leaves, got_def = jax.tree.flatten(loaded)
        want = [tuple(a.shape[1:]) for a in want_leaves]  # minus the runs axis
        got = [tuple(a.shape) for a in got_leaves]
        if want_def != got_def or want != got:
            raise CheckpointError(
                f"{path}: its {name} do not fit this config's networks (saved shapes {got}, "
                f"needed {want})"
            )
    return params, info


def apply_warm_start(state, params: dict[str, Any]):
    """The batched ``state`` with every run's networks replaced by ``params`` (same placement;
    optimiser state, env state, keys and epoch stay those of the fresh run)."""

    def put(new, old):
        return jax.device_put(jnp.broadcast_to(new, old.shape).astype(old.dtype), old.sharding)

    return state.replace(**{k: jax.tree.map(put, v, getattr(state, k)) for k, v in params.items()})


def load_policy(path: str | Path, run: int = 0, step: int | None = None):
    """Loads a trained policy: returns (policy_fn(obs) -> action, trainer, info).

    ``policy_fn`` is jitted and deterministic (the Gaussian mean, transformed to [-1, 1]);
    ``path`` is a run directory or an exported policy; ``info`` as in ``load_policy_params``.
    """
    trainer, pp, norm, info = load_policy_params(path, run, step)
    return policy_fn(trainer, pp, norm), trainer, info


def policy_fn(trainer, policy_params, normalizer):
    """Jitted deterministic policy obs -> action in [-1, 1] (the Gaussian mean, transformed)."""
    return jax.jit(lambda obs: trainer.networks.deterministic(policy_params, normalizer, obs))


def saved_state_shape(config: TrainConfig, trainer):
    """The batched state tree a run of ``config`` saved (``jax.eval_shape``): with LfD on it
    holds what the method keeps (separate-step Adam state, BC losses), so it is shaped by a
    trainer of ``config`` itself, given stand-in demo frames (``trainer`` is its LfD-free twin)."""
    if max(config.ratios) <= 0:
        return trainer.abstract_state()
    import jax.numpy as jnp

    from demoppo_jax.guidance.base import DemoFrames
    from demoppo_jax.train import make_train

    env = trainer.env
    obs, one = jnp.zeros((1, env.observation_size)), jnp.zeros((1,))
    stand_in = DemoFrames(obs, obs, jnp.zeros((1, env.action_size)), one, one)
    lfd_trainer = make_train(config, demos=stand_in, env=env)
    return lfd_trainer.abstract_state()


def _without_lfd(config: TrainConfig) -> TrainConfig:
    """Same networks and env, no demonstrations needed (for evaluation / policy loading)."""
    import dataclasses

    def no_ratio(k, v):  # same grid (so the same state tree), every ratio 0
        return (k, tuple(0.0 for _ in v)) if k == "lfd.ratio" else (k, v)

    return dataclasses.replace(
        config,
        lfd=dataclasses.replace(config.lfd, ratio=0.0),
        lfd_sweep=tuple(0.0 for _ in config.lfd_sweep),
        sweep=tuple(no_ratio(k, v) for k, v in config.sweep),
    )

"""Expert-demonstration datasets: one validated ``.npz`` file per dataset.

A dataset is a flat sequence of ``N`` frames ``{s_t, s_t+1, r_t, a_t}`` from one or more
episodes of one environment. On disk it is a single NumPy ``.npz`` archive (see
``docs/demos.md``) holding these arrays, frame ``i`` being row ``i`` of each:

==============  ======================  =========  =============================================
name            shape                   dtype      meaning
==============  ======================  =========  =============================================
``obs``         ``[N, obs_size]``       float32    observation ``s_t`` the action was taken in
``next_obs``    ``[N, obs_size]``       float32    observation ``s_t+1`` reached by the step
``action``      ``[N, action_size]``    float32    action ``a_t``, every entry in ``[-1, 1]``
``reward``      ``[N]``                 float32    reward ``r_t`` of the step
``terminated``  ``[N]``                 bool       the step ended the episode (terminal state)
``truncated``   ``[N]``                 bool       the episode was cut by the time limit here
``episode_id``  ``[N]``                 int32      episode index, >= 0, non-decreasing
``__meta__``    ``[]``                  unicode    JSON header (below)
==============  ======================  =========  =============================================

The JSON header (``__meta__``, a 0-d unicode array, readable with ``allow_pickle=False``) has
the keys ``format_version`` (``FORMAT_VERSION``), ``env``, ``obs_size``, ``action_size``,
``num_frames``, ``num_episodes``, ``expert`` (``{"algo": ..., "train_steps": ...,
"checkpoint": ..., ...}``), ``episode_returns`` (one float per episode, in ``episode_id``
order), ``return_mean``, ``return_std`` (population std), ``seed``, ``package_version``,
``created_at`` (ISO-8601 UTC) and ``sha256`` (``compute_checksum`` of the arrays).

``save`` writes atomically; ``load`` checks everything it can (archive integrity, header,
version, checksum, dtypes, shapes, finiteness, the caller's env and sizes) and raises a
``DemoDatasetError`` naming the file and the problem. Loading never writes to the file.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import os
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "ACTION_TOLERANCE",
    "ARRAY_KEYS",
    "FORMAT_VERSION",
    "META_KEY",
    "DemoDataset",
    "DemoDatasetError",
    "bad_frames",
    "compute_checksum",
    "default_path",
    "from_arrays",
    "load",
    "save",
    "summary",
]

FORMAT_VERSION = 1
SUPPORTED_FORMAT_VERSIONS = (1,)
META_KEY = "__meta__"
#: Array names in checksum order, with their on-disk dtypes and ranks.
ARRAY_KEYS = ("obs", "next_obs", "action", "reward", "terminated", "truncated", "episode_id")
_DTYPES = {
    "obs": np.dtype(np.float32),
    "next_obs": np.dtype(np.float32),
    "action": np.dtype(np.float32),
    "reward": np.dtype(np.float32),
    "terminated": np.dtype(np.bool_),
    "truncated": np.dtype(np.bool_),
    "episode_id": np.dtype(np.int32),
}
_NDIM = {k: (2 if k in ("obs", "next_obs", "action") else 1) for k in ARRAY_KEYS}
#: Actions may overshoot [-1, 1] by this much (float round-off); they are then clipped.
ACTION_TOLERANCE = 1e-5
_REQUIRED_META = (
    "format_version",
    "env",
    "obs_size",
    "action_size",
    "num_frames",
    "num_episodes",
    "expert",
    "episode_returns",
    "return_mean",
    "return_std",
    "seed",
    "package_version",
    "created_at",
    "sha256",
)


class DemoDatasetError(ValueError):
    """A demonstration dataset (file or arrays) is missing, corrupt or does not fit."""


@flax.struct.dataclass
class DemoDataset:
    """Demonstration frames as device arrays (a pytree; ``meta`` is static metadata)."""

    obs: jax.Array  # [N, obs_size] float32
    next_obs: jax.Array  # [N, obs_size] float32
    action: jax.Array  # [N, action_size] float32 in [-1, 1]
    reward: jax.Array  # [N] float32
    terminated: jax.Array  # [N] bool
    truncated: jax.Array  # [N] bool
    episode_id: jax.Array  # [N] int32
    meta: dict = flax.struct.field(pytree_node=False)

    @property
    def num_frames(self) -> int:
        return int(self.obs.shape[0])

    @property
    def obs_size(self) -> int:
        return int(self.obs.shape[1])

    @property
    def action_size(self) -> int:
        return int(self.action.shape[1])

    @property
    def num_episodes(self) -> int:
        return int(self.meta["num_episodes"])

    @property
    def env(self) -> str:
        return str(self.meta["env"])


# --------------------------------------------------------------------------------------------
# helpers


def _package_version() -> str:
    try:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("demoppo-jax")
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover
        pass
    try:
        import demoppo_jax

        return str(getattr(demoppo_jax, "__version__", "unknown"))
    except Exception:  # pragma: no cover
        return "unknown"


def _now_iso() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _json_normalize(obj: Any, what: str) -> Any:
    """Round-trips ``obj`` through strict JSON so in-memory meta equals loaded meta."""
    try:
        return json.loads(json.dumps(obj, allow_nan=False, default=_json_default))
    except (TypeError, ValueError) as e:
        raise DemoDatasetError(f"{what} is not JSON-serialisable (finite values only): {e}") from e


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray | jax.Array):
        return np.asarray(o).tolist()
    if isinstance(o, os.PathLike):
        return os.fspath(o)
    raise TypeError(f"object of type {type(o).__name__} is not JSON serialisable")


def compute_checksum(arrays: Mapping[str, np.ndarray]) -> str:
    """sha256 hex digest of the dataset arrays.

    For each name in ``ARRAY_KEYS`` (in that order) it hashes the line
    ``f"{name}|{dtype.str}|{shape}\\n"`` (e.g. ``obs|<f4|(100, 3)``) followed by the array's
    C-order bytes, so any change of values, dtype or shape changes the digest.
    """
    h = hashlib.sha256()
    for name in ARRAY_KEYS:
        a = np.ascontiguousarray(np.asarray(arrays[name]))
        h.update(f"{name}|{a.dtype.str}|{tuple(int(s) for s in a.shape)}\n".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _episode_returns(reward: np.ndarray, episode_id: np.ndarray) -> list[float]:
    """Per-episode reward sums (float64 accumulation), in increasing ``episode_id`` order."""
    if reward.size == 0:
        return []
    _, inverse = np.unique(episode_id, return_inverse=True)
    sums = np.zeros(int(inverse.max()) + 1, np.float64)
    np.add.at(sums, inverse, reward.astype(np.float64))
    return [float(x) for x in sums]


def _return_stats(returns: list[float]) -> tuple[float, float]:
    if not returns:
        return 0.0, 0.0
    r = np.asarray(returns, np.float64)
    return float(r.mean()), float(r.std())


def _check_arrays(arrays: Mapping[str, np.ndarray], where: str) -> None:
    """Validates canonical-dtype arrays; raises ``DemoDatasetError`` prefixed by ``where``."""
    for k in ARRAY_KEYS:
        a = arrays[k]
        if a.dtype != _DTYPES[k]:
            raise DemoDatasetError(
                f"{where}: array '{k}' has dtype {a.dtype}, expected {_DTYPES[k]}"
            )
        if a.ndim != _NDIM[k]:
            shape = "[N, size]" if _NDIM[k] == 2 else "[N]"
            raise DemoDatasetError(
                f"{where}: array '{k}' must be {_NDIM[k]}-D {shape}, found shape {a.shape}"
            )
    n = arrays["obs"].shape[0]
    bad = {k: arrays[k].shape[0] for k in ARRAY_KEYS if arrays[k].shape[0] != n}
    if bad:
        lens = ", ".join(f"{k}={arrays[k].shape[0]}" for k in ARRAY_KEYS)
        raise DemoDatasetError(f"{where}: arrays have different numbers of frames ({lens})")
    if n == 0:
        raise DemoDatasetError(f"{where}: dataset is empty (0 frames)")
    if arrays["next_obs"].shape[1] != arrays["obs"].shape[1]:
        raise DemoDatasetError(
            f"{where}: next_obs has width {arrays['next_obs'].shape[1]}, expected obs width "
            f"{arrays['obs'].shape[1]}"
        )
    if arrays["obs"].shape[1] == 0 or arrays["action"].shape[1] == 0:
        raise DemoDatasetError(
            f"{where}: obs_size and action_size must be >= 1, found obs_size="
            f"{arrays['obs'].shape[1]}, action_size={arrays['action'].shape[1]}"
        )
    for k in ("obs", "next_obs", "action", "reward"):
        finite = np.isfinite(arrays[k])
        if not finite.all():
            idx = np.argwhere(~finite)[0]
            frame = int(idx[0])
            raise DemoDatasetError(
                f"{where}: array '{k}' has {int((~finite).sum())} non-finite value(s) "
                f"(NaN/inf), first at frame {frame}"
            )
    act = arrays["action"]
    lo, hi = float(act.min()), float(act.max())
    if lo < -1.0 - ACTION_TOLERANCE or hi > 1.0 + ACTION_TOLERANCE:
        frame = int(np.argwhere(np.abs(act) > 1.0 + ACTION_TOLERANCE)[0][0])
        raise DemoDatasetError(
            f"{where}: actions must lie in [-1, 1] (tolerance {ACTION_TOLERANCE:g}), found range "
            f"[{lo:.6g}, {hi:.6g}] (first offending frame {frame}); rescale your actions to the "
            "env's normalised [-1, 1] action space"
        )
    ep = arrays["episode_id"]
    if int(ep.min()) < 0:
        raise DemoDatasetError(f"{where}: episode_id must be >= 0, found {int(ep.min())}")
    dec = np.flatnonzero(np.diff(ep) < 0)
    if dec.size:
        i = int(dec[0])
        raise DemoDatasetError(
            f"{where}: episode_id must be non-decreasing (frames of one episode contiguous, in "
            f"time order), but frame {i} has {int(ep[i])} and frame {i + 1} has {int(ep[i + 1])}"
        )
    term, trunc = arrays["terminated"], arrays["truncated"]
    both = np.flatnonzero(term & trunc)
    if both.size:
        raise DemoDatasetError(
            f"{where}: frame {int(both[0])} is both terminated and truncated (a time limit is "
            "only a truncation when the step did not terminate)"
        )
    last_of_episode = np.append(ep[1:] != ep[:-1], True)
    mid = np.flatnonzero((term | trunc) & ~last_of_episode)
    if mid.size:
        i = int(mid[0])
        raise DemoDatasetError(
            f"{where}: frame {i} ends episode {int(ep[i])} (terminated/truncated) but is not its "
            "last frame; start a new episode_id after each episode end"
        )


def _check_meta_consistency(meta: Mapping[str, Any], arrays: Mapping[str, np.ndarray], where):
    found = {
        "obs_size": int(arrays["obs"].shape[1]),
        "action_size": int(arrays["action"].shape[1]),
        "num_frames": int(arrays["obs"].shape[0]),
        "num_episodes": int(np.unique(arrays["episode_id"]).size),
    }
    for k, v in found.items():
        if meta[k] != v:
            raise DemoDatasetError(f"{where}: header says {k}={meta[k]!r} but the arrays have {v}")
    rets = meta["episode_returns"]
    if not isinstance(rets, list) or len(rets) != found["num_episodes"]:
        n = len(rets) if isinstance(rets, list) else type(rets).__name__
        raise DemoDatasetError(
            f"{where}: header episode_returns has {n} entries, expected one per episode "
            f"({found['num_episodes']})"
        )


def _to_dataset(arrays: Mapping[str, np.ndarray], meta: dict) -> DemoDataset:
    return DemoDataset(**{k: jnp.asarray(arrays[k]) for k in ARRAY_KEYS}, meta=meta)


def _normalize_expert(expert: Mapping[str, Any] | str | None) -> dict:
    if expert is None:
        expert = {"algo": "user"}
    elif isinstance(expert, str):
        expert = {"algo": expert}
    elif not isinstance(expert, Mapping):
        raise DemoDatasetError(
            f"from_arrays: expert must be a dict like {{'algo': 'sac', 'train_steps': 1000000}}, "
            f"got {type(expert).__name__}"
        )
    expert = dict(expert)
    algo = expert.get("algo", "user")
    if not isinstance(algo, str) or not algo:
        raise DemoDatasetError(
            f"from_arrays: expert['algo'] must be a non-empty string, got {algo!r}"
        )
    steps = expert.get("train_steps")
    if steps is not None:
        if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 0:
            raise DemoDatasetError(
                f"from_arrays: expert['train_steps'] must be a non-negative int or None, "
                f"got {steps!r}"
            )
        steps = int(steps)
    ckpt = expert.get("checkpoint")
    if ckpt is not None:
        ckpt = os.fspath(ckpt)
    out = {"algo": algo, "train_steps": steps, "checkpoint": ckpt}
    out.update({k: v for k, v in expert.items() if k not in out})
    return _json_normalize(out, "from_arrays: expert")


# --------------------------------------------------------------------------------------------
# public API


def from_arrays(
    obs,
    next_obs,
    action,
    reward,
    terminated,
    truncated=None,
    episode_id=None,
    *,
    env: str,
    expert: Mapping[str, Any] | str | None = None,
    seed: int | None = None,
    episode_returns=None,
) -> DemoDataset:
    """Builds and validates a ``DemoDataset`` from frame arrays (numpy, jax or lists).

    Args:
      obs, next_obs: ``[N, obs_size]`` observations before / after each step.
      action: ``[N, action_size]`` actions in ``[-1, 1]`` (overshoot up to ``ACTION_TOLERANCE``
        is clipped, more is an error).
      reward: ``[N]`` rewards.
      terminated: ``[N]`` bool (or 0/1) — the step reached a terminal state.
      truncated: ``[N]`` bool (or 0/1) — the episode was cut by a time limit after this step;
        default all ``False``.
      episode_id: ``[N]`` non-negative, non-decreasing ints; default: a new episode starts after
        every frame that is terminated or truncated (so one episode if neither is ever set).
      env: registered environment name the frames come from (an env made by ``envs.make`` is
        also accepted and its ``env_name`` used).
      expert: where the actions come from, e.g. ``{"algo": "sac", "train_steps": 1_000_000,
        "checkpoint": "runs/sac/ckpt"}``; any extra JSON-serialisable keys are kept; a string is
        taken as ``{"algo": string}``; default ``{"algo": "user"}``.
      seed: seed used to record the frames (``None`` if unknown).
      episode_returns: per-episode returns in ``episode_id`` order; default: the per-episode
        sums of ``reward``.

    Raises:
      DemoDatasetError: on empty input, wrong ranks or inconsistent lengths/widths, non-finite
        values, out-of-range actions, decreasing ``episode_id``, an episode end that is not the
        last frame of its episode, or bad metadata.
    """
    where = "from_arrays"
    if not isinstance(env, str):
        env = getattr(env, "env_name", None)
    if not isinstance(env, str) or not env:
        raise DemoDatasetError(f"{where}: env must be a registered environment name, got {env!r}")
    n_guess = int(np.shape(terminated)[0]) if np.ndim(terminated) >= 1 else 0

    def as_np(x, name):
        try:
            return np.asarray(x)
        except Exception as e:  # ragged lists etc.
            raise DemoDatasetError(f"{where}: cannot convert '{name}' to an array: {e}") from e

    raw = {
        "obs": as_np(obs, "obs"),
        "next_obs": as_np(next_obs, "next_obs"),
        "action": as_np(action, "action"),
        "reward": as_np(reward, "reward"),
        "terminated": as_np(terminated, "terminated"),
        "truncated": (
            np.zeros(n_guess, bool) if truncated is None else as_np(truncated, "truncated")
        ),
    }
    for k, v in raw.items():
        if v.dtype == object or not (
            np.issubdtype(v.dtype, np.number) or np.issubdtype(v.dtype, np.bool_)
        ):
            raise DemoDatasetError(f"{where}: '{k}' must be numeric, got dtype {v.dtype}")
    for k in ("terminated", "truncated"):
        v = raw[k]
        if v.dtype != np.bool_:
            if v.size and not np.isin(v, (0, 1)).all():
                raise DemoDatasetError(
                    f"{where}: '{k}' must be boolean (or 0/1), found other values"
                )
            raw[k] = v.astype(bool)
    if raw["terminated"].ndim != 1 or raw["truncated"].ndim != 1:
        k = "terminated" if raw["terminated"].ndim != 1 else "truncated"
        raise DemoDatasetError(f"{where}: array '{k}' must be 1-D [N], found shape {raw[k].shape}")
    if episode_id is None:
        if raw["terminated"].shape != raw["truncated"].shape:
            raise DemoDatasetError(
                f"{where}: arrays have different numbers of frames (terminated="
                f"{raw['terminated'].shape[0]}, truncated={raw['truncated'].shape[0]})"
            )
        ends = (raw["terminated"] | raw["truncated"]).astype(np.int64)
        raw["episode_id"] = np.concatenate([[0], np.cumsum(ends)[:-1]]) if ends.size else ends
    else:
        ep = as_np(episode_id, "episode_id")
        if ep.size and not np.issubdtype(ep.dtype, np.integer):
            if not np.issubdtype(ep.dtype, np.number) or not np.all(np.mod(ep, 1) == 0):
                raise DemoDatasetError(f"{where}: episode_id must hold integers, got {ep.dtype}")
        raw["episode_id"] = ep
    if raw["episode_id"].size and (
        raw["episode_id"].max() > np.iinfo(np.int32).max
        or raw["episode_id"].min() < np.iinfo(np.int32).min
    ):
        raise DemoDatasetError(f"{where}: episode_id does not fit in int32")

    with np.errstate(over="ignore", invalid="ignore"):
        arrays = {k: raw[k].astype(_DTYPES[k], copy=True) for k in ARRAY_KEYS}
    _check_arrays(arrays, where)
    arrays["action"] = np.clip(arrays["action"], -1.0, 1.0)

    computed = _episode_returns(arrays["reward"], arrays["episode_id"])
    if episode_returns is None:
        returns = computed
    else:
        r = np.asarray(episode_returns, np.float64).reshape(-1)
        if r.size != len(computed):
            raise DemoDatasetError(
                f"{where}: episode_returns has {r.size} entries, expected one per episode "
                f"({len(computed)})"
            )
        if not np.isfinite(r).all():
            raise DemoDatasetError(f"{where}: episode_returns has non-finite values")
        returns = [float(x) for x in r]
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)):
        raise DemoDatasetError(f"{where}: seed must be an int or None, got {seed!r}")
    mean, std = _return_stats(returns)
    meta = {
        "format_version": FORMAT_VERSION,
        "env": env,
        "obs_size": int(arrays["obs"].shape[1]),
        "action_size": int(arrays["action"].shape[1]),
        "num_frames": int(arrays["obs"].shape[0]),
        "num_episodes": len(returns),
        "expert": _normalize_expert(expert),
        "episode_returns": returns,
        "return_mean": mean,
        "return_std": std,
        "seed": None if seed is None else int(seed),
        "package_version": _package_version(),
        "created_at": _now_iso(),
        "sha256": compute_checksum(arrays),
    }
    return _to_dataset(arrays, _json_normalize(meta, f"{where}: metadata"))


def bad_frames(dataset: DemoDataset) -> np.ndarray | None:
    """[N] bool: the frames of the episodes a mixed dataset's header lists as not the
    expert's (``expert.mix.bad_episode_ids``, written by ``make_demos mix.share=...``); None
    when the header lists none."""
    ids = ((dataset.meta.get("expert") or {}).get("mix") or {}).get("bad_episode_ids")
    if ids is None:
        return None
    return np.isin(np.asarray(dataset.episode_id), np.asarray(ids, np.int64))


def default_path(env_name: str, root: str | os.PathLike = "demos") -> Path:
    """Conventional location of an env's expert demos: ``<root>/<env_name>/expert.npz``."""
    return Path(root) / env_name / "expert.npz"


def save(dataset: DemoDataset, path: str | os.PathLike) -> Path:
    """Writes ``dataset`` to ``path`` (one ``.npz``) atomically and returns the path.

    The data are written to a temporary file in the destination directory and moved into
    place with ``os.replace``, so ``path`` holds either its old content or the complete new
    file, never a partial one. Parent directories are created. The header's structural fields
    (sizes, frame/episode counts) and ``sha256`` are recomputed from the arrays being written.
    """
    path = Path(path)
    if path.suffix != ".npz":
        raise DemoDatasetError(f"{path}: demo datasets must be saved with a .npz suffix")
    arrays = {}
    for k in ARRAY_KEYS:
        a = np.asarray(jax.device_get(getattr(dataset, k)))
        if a.dtype != _DTYPES[k]:
            a = a.astype(_DTYPES[k])
        arrays[k] = np.ascontiguousarray(a)
    where = f"cannot save {path}"
    _check_arrays(arrays, where)
    meta = dict(dataset.meta)
    missing = [k for k in _REQUIRED_META if k not in meta and k != "sha256"]
    if missing:
        raise DemoDatasetError(f"{where}: metadata lacks key(s) {missing}")
    meta.update(
        obs_size=int(arrays["obs"].shape[1]),
        action_size=int(arrays["action"].shape[1]),
        num_frames=int(arrays["obs"].shape[0]),
        num_episodes=int(np.unique(arrays["episode_id"]).size),
        sha256=compute_checksum(arrays),
    )
    _check_meta_consistency(meta, arrays, where)
    header = json.dumps(_json_normalize(meta, f"{where}: metadata"), sort_keys=True)

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays, **{META_KEY: np.array(header)})
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual file mode
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def load(
    path: str | os.PathLike,
    env: str | None = None,
    obs_size: int | None = None,
    action_size: int | None = None,
) -> DemoDataset:
    """Reads and validates a dataset file; returns device (jnp) arrays.

    ``env``, ``obs_size`` and ``action_size``, when given, must match the file (the env the
    trainer runs and its observation/action widths). The file is opened read-only and never
    modified.

    Raises:
      DemoDatasetError: the file is missing, not a (complete) ``.npz`` archive, lacks arrays or
        a parsable header, has an unsupported ``format_version``, fails its checksum, holds
        wrong dtypes/shapes, non-finite values or no frames, or does not match ``env`` /
        ``obs_size`` / ``action_size``. The message names the file and the problem.
    """
    path = Path(path)
    if not path.exists():
        raise DemoDatasetError(f"{path}: demo file not found")
    if not path.is_file():
        raise DemoDatasetError(f"{path}: not a regular file")
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
            f.seek(0)
            if magic == b"\x93NUM":
                raise DemoDatasetError(
                    f"{path}: not a demo dataset: file is a single .npy array, expected an .npz"
                )
            if not magic:
                raise DemoDatasetError(f"{path}: not a demo dataset: file is empty (0 bytes)")
            if magic[:2] != b"PK":
                raise DemoDatasetError(
                    f"{path}: not a demo dataset: the bytes are not an .npz (zip) archive "
                    f"(starts with {magic!r})"
                )
            arrays, meta = _read_npz(f, path)
    except DemoDatasetError:
        raise
    except OSError as e:
        raise DemoDatasetError(f"{path}: cannot read file: {e}") from e

    where = str(path)
    if env is not None and meta["env"] != env:
        raise DemoDatasetError(f"{where}: dataset is for env {meta['env']!r}, expected {env!r}")
    for k in ARRAY_KEYS:
        a = arrays[k]
        if a.dtype != _DTYPES[k] or a.ndim != _NDIM[k]:
            _check_arrays(arrays, where)  # raises with a precise message
    for name, want, got in (
        ("obs_size", obs_size, arrays["obs"].shape[1]),
        ("action_size", action_size, arrays["action"].shape[1]),
    ):
        if want is not None and int(want) != int(got):
            raise DemoDatasetError(
                f"{where}: {name} mismatch: expected {int(want)} (env {env or meta['env']!r}), "
                f"found {int(got)} in the file"
            )
    digest = compute_checksum(arrays)
    if digest != meta["sha256"]:
        raise DemoDatasetError(
            f"{where}: checksum mismatch, the arrays were modified or corrupted "
            f"(header sha256 {meta['sha256'][:16]}..., arrays hash to {digest[:16]}...)"
        )
    _check_arrays(arrays, where)
    _check_meta_consistency(meta, arrays, where)
    return _to_dataset(arrays, meta)


def _read_npz(f, path: Path) -> tuple[dict[str, np.ndarray], dict]:
    try:
        npz = np.load(f, allow_pickle=False)
    except Exception as e:
        raise DemoDatasetError(
            f"{path}: not a valid .npz archive (truncated or corrupted?): {type(e).__name__}: {e}"
        ) from e
    if not isinstance(npz, np.lib.npyio.NpzFile):  # pragma: no cover - magic checked above
        raise DemoDatasetError(f"{path}: not an .npz archive")
    with npz:
        files = set(npz.files)
        if META_KEY not in files:
            raise DemoDatasetError(
                f"{path}: missing metadata header '{META_KEY}' (not a demoppo demo file?)"
            )
        try:
            raw = npz[META_KEY]
            if raw.dtype.kind not in "US" or raw.ndim != 0:
                raise ValueError(f"expected a 0-d string array, found {raw.dtype} {raw.shape}")
            text = raw.item()
            text = text.decode("utf-8") if isinstance(text, bytes) else text
            meta = json.loads(text)
        except Exception as e:
            raise DemoDatasetError(
                f"{path}: unparsable metadata header '{META_KEY}': {type(e).__name__}: {e}"
            ) from e
        if not isinstance(meta, dict):
            raise DemoDatasetError(
                f"{path}: metadata header must be a JSON object, found {type(meta).__name__}"
            )
        if "format_version" not in meta:
            raise DemoDatasetError(f"{path}: metadata header lacks 'format_version'")
        version = meta["format_version"]
        if version not in SUPPORTED_FORMAT_VERSIONS or isinstance(version, bool):
            raise DemoDatasetError(
                f"{path}: unsupported format_version {version!r}; this demoppo-jax "
                f"({_package_version()}) reads {list(SUPPORTED_FORMAT_VERSIONS)}"
            )
        missing_meta = [k for k in _REQUIRED_META if k not in meta]
        if missing_meta:
            raise DemoDatasetError(f"{path}: metadata header lacks key(s) {missing_meta}")
        if not isinstance(meta["sha256"], str):
            raise DemoDatasetError(f"{path}: metadata 'sha256' must be a hex string")
        missing = [k for k in ARRAY_KEYS if k not in files]
        if missing:
            raise DemoDatasetError(
                f"{path}: missing array(s) {missing}; a demo file holds {list(ARRAY_KEYS)}"
            )
        arrays = {}
        for k in ARRAY_KEYS:
            try:
                arrays[k] = npz[k]
            except (zipfile.BadZipFile, EOFError, ValueError, OSError, KeyError) as e:
                raise DemoDatasetError(
                    f"{path}: array '{k}' is corrupted or truncated: {type(e).__name__}: {e}"
                ) from e
    return arrays, meta


def summary(dataset: DemoDataset) -> dict:
    """Plain-python summary: sizes, counts, return and action statistics, expert info."""
    meta = dataset.meta
    returns = np.asarray(meta.get("episode_returns", []), np.float64)
    action = np.asarray(dataset.action)
    ep = np.asarray(dataset.episode_id)
    _, lengths = np.unique(ep, return_counts=True)
    expert = meta.get("expert", {}) or {}
    return {
        "env": meta.get("env"),
        "obs_size": dataset.obs_size,
        "action_size": dataset.action_size,
        "num_frames": dataset.num_frames,
        "num_episodes": int(lengths.size),
        "episode_length_mean": float(lengths.mean()) if lengths.size else 0.0,
        "episode_length_min": int(lengths.min()) if lengths.size else 0,
        "episode_length_max": int(lengths.max()) if lengths.size else 0,
        "num_terminated": int(np.asarray(dataset.terminated).sum()),
        "num_truncated": int(np.asarray(dataset.truncated).sum()),
        "return_mean": float(returns.mean()) if returns.size else math.nan,
        "return_std": float(returns.std()) if returns.size else math.nan,
        "return_min": float(returns.min()) if returns.size else math.nan,
        "return_max": float(returns.max()) if returns.size else math.nan,
        "reward_mean": float(np.asarray(dataset.reward, np.float64).mean()),
        "action_min": [float(x) for x in action.min(axis=0)],
        "action_max": [float(x) for x in action.max(axis=0)],
        "expert_algo": expert.get("algo"),
        "expert_train_steps": expert.get("train_steps"),
        "expert_checkpoint": expert.get("checkpoint"),
        "seed": meta.get("seed"),
        "format_version": meta.get("format_version"),
        "package_version": meta.get("package_version"),
        "created_at": meta.get("created_at"),
        "sha256": meta.get("sha256"),
    }

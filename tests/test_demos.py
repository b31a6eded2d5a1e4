"""Demonstration-dataset layer: format round trip, validation, recording and the inspect CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.base import Env, State

from demoppo_jax import demos, envs
from demoppo_jax.demos import ARRAY_KEYS, META_KEY, DemoDatasetError
from demoppo_jax.experiments import inspect_demos
from demoppo_jax.recording import record_episodes

REPO = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------------------------------
# helpers


def _frames(num_episodes=3, length=4, obs_size=3, action_size=2, seed=0):
    rng = np.random.default_rng(seed)
    n = num_episodes * length
    ep = np.repeat(np.arange(num_episodes), length)
    last = np.append(ep[1:] != ep[:-1], True)
    return dict(
        obs=rng.normal(size=(n, obs_size)).astype(np.float32),
        next_obs=rng.normal(size=(n, obs_size)).astype(np.float32),
        action=rng.uniform(-1, 1, size=(n, action_size)).astype(np.float32),
        reward=rng.normal(size=n).astype(np.float32),
        terminated=np.zeros(n, bool),
        truncated=last.copy(),
        episode_id=ep.astype(np.int32),
    )


def _dataset(**kw):
    return demos.from_arrays(
        **_frames(**kw),
        env="probe_reach",
        expert={"algo": "sac", "train_steps": 1000, "checkpoint": "runs/sac/ckpt"},
        seed=7,
    )


@pytest.fixture
def good_file(tmp_path):
    return demos.save(_dataset(), tmp_path / "probe_reach" / "expert.npz")


def _read_raw(path):
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in ARRAY_KEYS}
        meta = json.loads(str(z[META_KEY]))
    return arrays, meta


def _write_raw(path, arrays, meta=None, header=None, rehash=False):
    """Writes an .npz by hand (bypassing save's checks) to craft bad files."""
    arrays = dict(arrays)
    extra = {}
    if meta is not None:
        meta = dict(meta)
        if rehash:
            meta["sha256"] = demos.compute_checksum(arrays)
        extra[META_KEY] = np.array(json.dumps(meta))
    if header is not None:
        extra[META_KEY] = header
    np.savez(path, **arrays, **extra)
    return path


def _rejects(path, match, **kw):
    with pytest.raises(DemoDatasetError, match=match) as e:
        demos.load(path, **kw)
    assert str(path) in str(e.value)
    return str(e.value)


# ------------------------------------------------------------------------------------------
# round trip


def test_round_trip_equal_arrays_and_meta(good_file):
    ds = _dataset()
    back = demos.load(good_file, env="probe_reach", obs_size=3, action_size=2)
    for k in ARRAY_KEYS:
        a, b = getattr(ds, k), getattr(back, k)
        assert isinstance(b, jax.Array)
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert back.meta == {**ds.meta, "created_at": back.meta["created_at"]}
    assert back.num_frames == 12 and back.obs_size == 3 and back.action_size == 2
    m = back.meta
    assert m["format_version"] == demos.FORMAT_VERSION
    assert m["env"] == "probe_reach" and m["num_episodes"] == 3 and m["seed"] == 7
    assert m["expert"] == {"algo": "sac", "train_steps": 1000, "checkpoint": "runs/sac/ckpt"}
    assert m["package_version"] and m["created_at"].endswith("+00:00")
    assert m["sha256"] == demos.compute_checksum(
        {k: np.asarray(getattr(ds, k)) for k in ARRAY_KEYS}
    )
    np.testing.assert_allclose(m["return_mean"], np.mean(m["episode_returns"]))
    np.testing.assert_allclose(m["return_std"], np.std(m["episode_returns"]))
    # Ready for jit: a pytree whose static meta does not block tracing.
    total = jax.jit(lambda d: d.reward.sum())(back)
    np.testing.assert_allclose(total, np.asarray(ds.reward).sum(), rtol=1e-6)


def test_exact_meta_round_trip_and_resave(tmp_path):
    ds = _dataset()
    p1 = demos.save(ds, tmp_path / "a.npz")
    back = demos.load(p1)
    assert back.meta == ds.meta
    p2 = demos.save(back, tmp_path / "b.npz")
    assert demos.load(p2).meta == ds.meta


def test_default_path_and_summary(good_file):
    assert demos.default_path("ant") == Path("demos/ant/expert.npz")
    assert demos.default_path("ant", root="/x") == Path("/x/ant/expert.npz")
    ds = demos.load(good_file)
    s = demos.summary(ds)
    rets = np.asarray(ds.meta["episode_returns"])
    assert s["num_frames"] == 12 and s["num_episodes"] == 3
    assert s["obs_size"] == 3 and s["action_size"] == 2
    assert s["return_min"] == pytest.approx(rets.min()) and s["return_max"] == rets.max()
    assert s["action_min"] == pytest.approx(np.asarray(ds.action).min(0).tolist())
    assert s["action_max"] == pytest.approx(np.asarray(ds.action).max(0).tolist())
    assert s["expert_algo"] == "sac" and s["expert_train_steps"] == 1000
    json.dumps(s)  # plain python


def test_save_is_atomic_and_creates_dirs(tmp_path, monkeypatch):
    target = tmp_path / "deep" / "er" / "expert.npz"
    demos.save(_dataset(), target)
    assert target.exists() and os.listdir(target.parent) == ["expert.npz"]
    before = target.read_bytes()

    def boom(f, **kw):
        f.write(b"PK\x03\x04 partial")
        raise OSError("disk full")

    monkeypatch.setattr(demos.np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        demos.save(_dataset(seed=1), target)
    assert target.read_bytes() == before  # old content intact
    assert os.listdir(target.parent) == ["expert.npz"]  # no temp file left behind
    with pytest.raises(DemoDatasetError, match=".npz"):
        demos.save(_dataset(), tmp_path / "x.npy")


# ------------------------------------------------------------------------------------------
# load rejections


def test_missing_file(tmp_path):
    _rejects(tmp_path / "nope.npz", "not found")


def test_garbled_and_non_npz_files(tmp_path):
    p = tmp_path / "garbled.npz"
    p.write_bytes(np.random.default_rng(0).bytes(2000))
    _rejects(p, "not a demo dataset|not a valid .npz")
    p.write_text("hello, I am text")
    _rejects(p, "not a demo dataset")
    p.write_bytes(b"")
    _rejects(p, "empty")
    np.save(tmp_path / "arr.npy", np.zeros(3))
    _rejects(tmp_path / "arr.npy", r"\.npy")
    p.write_bytes(b"PK\x03\x04" + b"\x00" * 100)  # zip magic, garbage after
    _rejects(p, "not a valid .npz")


def test_truncated_file(good_file, tmp_path):
    data = good_file.read_bytes()
    for frac in (0.5, 0.9, 0.99):
        p = tmp_path / f"trunc{frac}.npz"
        p.write_bytes(data[: int(len(data) * frac)])
        _rejects(p, "truncated or corrupted")


def test_corrupted_array_bytes(good_file, tmp_path):
    data = bytearray(good_file.read_bytes())
    arrays, _ = _read_raw(good_file)
    off = bytes(data).find(arrays["obs"].tobytes())
    assert off > 0
    data[off + 5] ^= 0xFF
    p = tmp_path / "flip.npz"
    p.write_bytes(bytes(data))
    _rejects(p, "corrupted|checksum")


def test_missing_array(good_file, tmp_path):
    arrays, meta = _read_raw(good_file)
    del arrays["reward"]
    _rejects(_write_raw(tmp_path / "m.npz", arrays, meta), r"missing array\(s\) \['reward'\]")


def test_missing_or_bad_header(good_file, tmp_path):
    arrays, meta = _read_raw(good_file)
    _rejects(_write_raw(tmp_path / "a.npz", arrays), "missing metadata header")
    _rejects(
        _write_raw(tmp_path / "b.npz", arrays, header=np.array("{not json")),
        "unparsable metadata header",
    )
    _rejects(
        _write_raw(tmp_path / "c.npz", arrays, header=np.arange(3)), "unparsable metadata header"
    )
    _rejects(_write_raw(tmp_path / "d.npz", arrays, header=np.array("[1, 2]")), "JSON object")
    no_env = {k: v for k, v in meta.items() if k != "env"}
    _rejects(_write_raw(tmp_path / "e.npz", arrays, no_env), r"lacks key\(s\) \['env'\]")
    inconsistent = {**meta, "num_frames": 99}
    _rejects(_write_raw(tmp_path / "f.npz", arrays, inconsistent), "num_frames=99")


def test_unsupported_format_version(good_file, tmp_path):
    arrays, meta = _read_raw(good_file)
    msg = _rejects(
        _write_raw(tmp_path / "v.npz", arrays, {**meta, "format_version": 99}),
        "unsupported format_version 99",
    )
    assert "[1]" in msg
    no_version = {k: v for k, v in meta.items() if k != "format_version"}
    _rejects(_write_raw(tmp_path / "w.npz", arrays, no_version), "format_version")


def test_checksum_mismatch(good_file, tmp_path):
    arrays, meta = _read_raw(good_file)
    arrays["obs"] = arrays["obs"].copy()
    arrays["obs"][3, 1] += 1.0
    _rejects(_write_raw(tmp_path / "c.npz", arrays, meta), "checksum mismatch")
    arrays, meta = _read_raw(good_file)
    _rejects(
        _write_raw(tmp_path / "h.npz", arrays, {**meta, "sha256": "0" * 64}), "checksum mismatch"
    )


def test_wrong_env_and_sizes(good_file):
    msg = _rejects(good_file, "dataset is for env", env="ant")
    assert "'probe_reach'" in msg and "'ant'" in msg
    msg = _rejects(good_file, "obs_size mismatch", env="probe_reach", obs_size=27)
    assert "expected 27" in msg and "found 3" in msg
    msg = _rejects(good_file, "action_size mismatch", action_size=8)
    assert "expected 8" in msg and "found 2" in msg


def test_non_finite_values(good_file, tmp_path):
    for key, bad in (("obs", np.nan), ("reward", np.inf), ("action", np.nan)):
        arrays, meta = _read_raw(good_file)
        arrays[key] = arrays[key].copy()
        arrays[key].flat[4] = bad
        p = _write_raw(tmp_path / f"{key}.npz", arrays, meta, rehash=True)
        _rejects(p, f"'{key}' has 1 non-finite")


def test_wrong_dtype_shape_and_range(good_file, tmp_path):
    arrays, meta = _read_raw(good_file)
    a64 = {**arrays, "obs": arrays["obs"].astype(np.float64)}
    _rejects(_write_raw(tmp_path / "d.npz", a64, meta, rehash=True), "dtype float64")
    short = {**arrays, "reward": arrays["reward"][:-1]}
    _rejects(_write_raw(tmp_path / "s.npz", short, meta, rehash=True), "different numbers")
    flat = {**arrays, "action": arrays["action"][:, 0]}
    _rejects(_write_raw(tmp_path / "f.npz", flat, meta, rehash=True), "must be 2-D")
    big = {**arrays, "action": arrays["action"] * 3}
    _rejects(_write_raw(tmp_path / "r.npz", big, meta, rehash=True), r"\[-1, 1\]")


def test_empty_dataset(good_file, tmp_path):
    arrays, meta = _read_raw(good_file)
    empty = {k: v[:0] for k, v in arrays.items()}
    meta = {**meta, "num_frames": 0, "num_episodes": 0, "episode_returns": []}
    _rejects(_write_raw(tmp_path / "e.npz", empty, meta, rehash=True), "empty")


def test_load_never_mutates_file(good_file, tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(good_file.read_bytes()[:300])
    for p, kw in ((good_file, {}), (good_file, {"env": "ant"}), (bad, {})):
        before = (p.read_bytes(), os.stat(p).st_mtime_ns, os.stat(p).st_mode)
        try:
            demos.load(p, **kw)
        except DemoDatasetError:
            pass
        after = (p.read_bytes(), os.stat(p).st_mtime_ns, os.stat(p).st_mode)
        assert before == after
    assert sorted(os.listdir(good_file.parent)) == ["expert.npz"]
    # A read-only file loads fine (opened read-only).
    os.chmod(good_file, 0o444)
    try:
        demos.load(good_file)
    finally:
        os.chmod(good_file, 0o644)


# ------------------------------------------------------------------------------------------
# from_arrays validation


def test_from_arrays_defaults():
    f = _frames()
    ds = demos.from_arrays(
        f["obs"], f["next_obs"], f["action"], f["reward"], f["terminated"], env="probe_reach"
    )
    assert ds.meta["num_episodes"] == 1  # no episode ends marked -> one episode
    assert not bool(ds.truncated.any())
    assert ds.meta["expert"] == {"algo": "user", "train_steps": None, "checkpoint": None}
    assert ds.meta["seed"] is None
    # episode_id derived from episode ends; returns from rewards.
    ds = demos.from_arrays(**{k: v for k, v in f.items() if k != "episode_id"}, env="x")
    np.testing.assert_array_equal(np.asarray(ds.episode_id), f["episode_id"])
    want = [float(f["reward"][f["episode_id"] == i].astype(np.float64).sum()) for i in range(3)]
    np.testing.assert_allclose(ds.meta["episode_returns"], want)
    # Lists and 0/1 ints are accepted and cast to the canonical dtypes.
    ds = demos.from_arrays(
        [[0.0], [1.0]], [[1.0], [2.0]], [[0.5], [-0.5]], [1, 2], [0, 1], env="x", seed=3
    )
    assert ds.obs.dtype == jnp.float32 and ds.terminated.dtype == jnp.bool_
    assert ds.episode_id.dtype == jnp.int32 and ds.meta["episode_returns"] == [3.0]


def test_from_arrays_action_tolerance_clips():
    f = _frames()
    f["action"][0, 0] = 1.0 + 1e-6
    ds = demos.from_arrays(**f, env="x")
    assert float(ds.action.max()) <= 1.0


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda f: f.update(reward=f["reward"][:-1]), "different numbers of frames"),
        (lambda f: f.update(next_obs=f["next_obs"][:, :2]), "next_obs has width 2"),
        (lambda f: f["obs"].__setitem__((2, 0), np.nan), "'obs' has 1 non-finite"),
        (lambda f: f["reward"].__setitem__(5, np.inf), "'reward' has 1 non-finite"),
        (lambda f: f["action"].__setitem__((1, 1), 1.5), r"actions must lie in \[-1, 1\]"),
        (lambda f: f["action"].__setitem__((1, 1), -1.01), "first offending frame 1"),
        (lambda f: f.update({k: v[:0] for k, v in f.items()}), "empty"),
        (lambda f: f.update(obs=f["obs"][:, 0]), "'obs' must be 2-D"),
        (lambda f: f.update(action=f["action"][:, 0]), "'action' must be 2-D"),
        (lambda f: f.update(reward=f["reward"][:, None]), "'reward' must be 1-D"),
        (lambda f: f.update(action=np.zeros((12, 0), np.float32)), "obs_size and action_size"),
        (lambda f: f.update(episode_id=f["episode_id"][::-1].copy()), "non-decreasing"),
        (lambda f: f["episode_id"].__setitem__(slice(None), -1), "must be >= 0"),
        (lambda f: f["terminated"].__setitem__(1, True), "not its last frame"),
        (lambda f: f["terminated"].__setitem__(3, True), "both terminated and truncated"),
        (lambda f: f.update(terminated=np.full(12, 2)), "boolean"),
        (lambda f: f.update(obs=np.array(["a"] * 12)), "numeric"),
    ],
)
def test_from_arrays_rejects(mutate, match):
    f = _frames()
    mutate(f)
    with pytest.raises(DemoDatasetError, match=match):
        demos.from_arrays(**f, env="probe_reach")


def test_from_arrays_rejects_bad_metadata():
    f = _frames()
    with pytest.raises(DemoDatasetError, match="episode_returns has 2 entries"):
        demos.from_arrays(**f, env="x", episode_returns=[1.0, 2.0])
    with pytest.raises(DemoDatasetError, match="JSON"):
        demos.from_arrays(**f, env="x", expert={"algo": "sac", "blob": object()})
    with pytest.raises(DemoDatasetError, match="train_steps"):
        demos.from_arrays(**f, env="x", expert={"algo": "sac", "train_steps": -1})
    with pytest.raises(DemoDatasetError, match="env must be"):
        demos.from_arrays(**f, env="")
    with pytest.raises(DemoDatasetError, match="seed"):
        demos.from_arrays(**f, env="x", seed="zero")
    assert isinstance(DemoDatasetError("x"), ValueError)


# ------------------------------------------------------------------------------------------
# recording


def _random_policy(obs, key):
    return jax.random.uniform(key, obs.shape, minval=-1.0, maxval=1.0)


def test_record_probe_reach_full_episodes():
    env = envs.make("probe_reach")
    t = env.episode_length
    rec = record_episodes(
        env, _random_policy, num_episodes=5, key=jax.random.key(0), max_parallel=2
    )
    n = 5 * t
    assert rec["obs"].shape == (n, 2) and rec["next_obs"].shape == (n, 2)
    assert rec["action"].shape == (n, 2) and rec["reward"].shape == (n,)
    assert rec["obs"].dtype == np.float32 and rec["terminated"].dtype == np.bool_
    np.testing.assert_array_equal(rec["episode_id"], np.repeat(np.arange(5), t))
    assert not rec["terminated"].any()
    np.testing.assert_array_equal(rec["truncated"], np.tile(np.arange(t) == t - 1, 5))
    # next_obs of a step is the obs of the following step within an episode.
    same_ep = rec["episode_id"][1:] == rec["episode_id"][:-1]
    np.testing.assert_array_equal(rec["next_obs"][:-1][same_ep], rec["obs"][1:][same_ep])
    # probe_reach reward: 1 - |a - target|^2 / d, target = obs.
    want = 1.0 - np.sum((rec["action"] - rec["obs"]) ** 2, axis=1) / 2
    np.testing.assert_allclose(rec["reward"], want, rtol=1e-5, atol=1e-6)
    sums = [rec["reward"][rec["episode_id"] == i].astype(np.float64).sum() for i in range(5)]
    np.testing.assert_allclose(rec["episode_returns"], sums, rtol=1e-12)
    assert np.abs(rec["action"]).max() <= 1.0

    ds = demos.from_arrays(**rec, env="probe_reach", expert={"algo": "user"}, seed=0)
    np.testing.assert_allclose(ds.meta["episode_returns"], sums, rtol=1e-12)
    assert ds.meta["num_frames"] == n and ds.meta["num_episodes"] == 5


def test_record_deterministic_and_grouping_invariant_obs():
    env = envs.make("probe_reach", episode_length=3)
    expert = lambda obs, key: obs  # optimal, deterministic
    a = record_episodes(env, expert, num_episodes=4, key=jax.random.key(1))
    b = record_episodes(
        env, expert, num_episodes=4, key=jax.random.key(1), max_parallel=3, progress=True
    )
    for k in ("obs", "next_obs", "action", "reward", "episode_id", "truncated"):
        np.testing.assert_array_equal(a[k], b[k])
    np.testing.assert_allclose(a["episode_returns"], 3.0, rtol=1e-6)
    c = record_episodes(env, expert, num_episodes=4, key=jax.random.key(2))
    assert not np.array_equal(a["obs"], c["obs"])


class _CountdownEnv(Env):
    """Terminates after a random number of steps in {1, ..., 6}; obs = [t, limit]."""

    def reset(self, rng):
        limit = jax.random.randint(rng, (), 1, 7).astype(jnp.float32)
        obs = jnp.stack([jnp.zeros(()), limit])
        return State(None, obs, jnp.zeros(()), jnp.zeros(()), {}, {})

    def step(self, state, action):
        t = state.obs[0] + 1.0
        obs = jnp.stack([t, state.obs[1]])
        done = (t >= state.obs[1]).astype(jnp.float32)
        return state.replace(obs=obs, reward=jnp.ones(()) + action[0], done=done)

    @property
    def observation_size(self):
        return 2

    @property
    def action_size(self):
        return 1

    @property
    def backend(self):
        return "jax"


def test_record_masks_steps_after_termination():
    policy = lambda obs, key: jnp.full((obs.shape[0], 1), 0.5)
    rec = record_episodes(
        _CountdownEnv(),
        policy,
        num_episodes=12,
        key=jax.random.key(3),
        episode_length=4,
        max_parallel=5,
    )
    ids = rec["episode_id"]
    assert rec["episode_returns"].shape == (12,)
    for i in range(12):
        sel = ids == i
        limit = int(rec["obs"][sel][0, 1])
        length = min(limit, 4)
        assert sel.sum() == length
        np.testing.assert_array_equal(rec["obs"][sel][:, 0], np.arange(length))
        assert rec["terminated"][sel][-1] == (limit <= 4)
        assert rec["truncated"][sel][-1] == (limit > 4)
        assert not (rec["terminated"][sel][:-1] | rec["truncated"][sel][:-1]).any()
        assert rec["episode_returns"][i] == pytest.approx(1.5 * length)
    demos.from_arrays(**rec, env="countdown")  # passes validation

    one = record_episodes(envs.make("probe_value"), policy, num_episodes=3, key=jax.random.key(0))
    assert one["obs"].shape == (3, 2) and one["terminated"].all() and not one["truncated"].any()


def test_record_end_to_end_file(tmp_path):
    env = envs.make("probe_reach")
    rec = record_episodes(env, lambda o, k: o, num_episodes=3, key=jax.random.key(0))
    ds = demos.from_arrays(
        **rec, env="probe_reach", expert={"algo": "ppo", "train_steps": 0}, seed=0
    )
    p = demos.save(ds, demos.default_path("probe_reach", root=tmp_path))
    back = demos.load(
        p, env="probe_reach", obs_size=env.observation_size, action_size=env.action_size
    )
    assert back.meta == ds.meta
    assert back.meta["return_mean"] == pytest.approx(env.episode_length)


def test_record_rejects_bad_arguments():
    env = envs.make("probe_reach")
    with pytest.raises(ValueError, match="num_episodes"):
        record_episodes(env, _random_policy, num_episodes=0, key=jax.random.key(0))
    with pytest.raises(ValueError, match="episode_length"):
        record_episodes(_CountdownEnv(), _random_policy, num_episodes=1, key=jax.random.key(0))
    with pytest.raises(ValueError, match="max_parallel"):
        record_episodes(env, _random_policy, num_episodes=2, key=jax.random.key(0), max_parallel=0)


# ------------------------------------------------------------------------------------------
# inspect CLI


def test_inspect_cli_good_file(good_file, tmp_path, capsys):
    png = tmp_path / "plots" / "returns.png"
    assert inspect_demos.main([str(good_file), "--env", "probe_reach", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    for s in (
        "probe_reach",
        "frames:        12",
        "episodes:      3",
        "algo=sac",
        "train_steps=1,000",
        "checksum",
        "OK",
        "action min",
    ):
        assert s in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert inspect_demos.main([str(good_file), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["num_frames"] == 12


def test_inspect_cli_bad_file(good_file, tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(good_file.read_bytes()[:200])
    assert inspect_demos.main([str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and str(bad) in err and "\n" not in err
    assert inspect_demos.main([str(good_file), "--env", "ant"]) == 2
    assert "expected 'ant'" in capsys.readouterr().err

    proc = subprocess.run(
        [sys.executable, "-m", "experiments.inspect_demos", str(bad)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("error:")
    assert proc.stdout == ""


@pytest.mark.parametrize("env_name", ["hopper", "swimmer", "ant", "humanoid"])
def test_shipped_expert_policies_load(env_name):
    # demos/<env>/expert_ppo/policy/ is what `make_demos expert.checkpoint=...` re-records from.
    from demoppo_jax import checkpoint as ckpt

    path = Path(__file__).parents[1] / "demos" / env_name / "expert_ppo" / "policy"
    fn, trainer, info = ckpt.load_policy(path)
    assert trainer.config.env == env_name and info["train_steps"] >= 1_000_000
    obs = jnp.zeros((3, trainer.env.observation_size))
    act = np.asarray(fn(obs))
    assert act.shape == (3, trainer.env.action_size) and np.all(np.abs(act) <= 1.0)


@pytest.mark.parametrize(
    "name", ["ppo_2000steps", "ppo_2000steps_gpu", "ppo_2000steps_cpu", "demoppo_2000steps_cpu",
             "ppo_2000steps_ft"],
)  # fmt: skip
def test_shipped_jaka_policies_load(name):
    # demos/jaka/<name>/policy: warm starts (init_from=) and bench/robot_distance.py's input
    from demoppo_jax import checkpoint as ckpt

    path = Path(__file__).parents[1] / "demos" / "jaka" / name / "policy"
    fn, trainer, info = ckpt.load_policy(path)
    assert trainer.config.env == "jaka" and trainer.env.episode_length == 2000
    assert info["train_steps"] >= 1_000_000
    act = np.asarray(fn(jnp.zeros((3, trainer.env.observation_size))))
    assert act.shape == (3, trainer.env.action_size) and np.all(np.abs(act) <= 1.0)
    if name == "ppo_2000steps_ft":  # fine-tuned under heavier contact weights: loads with them
        assert dict(trainer.config.env_overrides) == {"clearance_weight": 40.0,
                                                       "contact_weight": 100.0}  # fmt: skip


def test_shipped_hopper_sac_expert_and_dataset():
    # demos/hopper/expert_sac/ (Brax SAC params) re-records the shipped demos/hopper/expert.npz
    from demoppo_jax.experiments.make_demos import _sac_policy

    root = Path(__file__).parents[1] / "demos" / "hopper"
    env = envs.make("hopper")
    policy, steps = _sac_policy(root / "expert_sac", env)
    assert steps >= 1_000_000
    act = np.asarray(policy(jnp.zeros((3, env.observation_size)), jax.random.PRNGKey(0)))
    assert act.shape == (3, env.action_size) and np.all(np.abs(act) <= 1.0)
    ds = demos.load(root / "expert.npz", env="hopper")
    assert ds.meta["expert"]["algo"] == "sac" and ds.meta["num_episodes"] >= 40
    assert ds.meta["return_mean"] >= 2500  # above make_demos' expert bar for hopper

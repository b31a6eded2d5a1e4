"""Reliability: a long run never loses its work (pure-JAX probe envs on CPU only).

* NaN guard: the first non-finite obs/loss/params stops the job naming epoch, run, seed and
  quantity; the last good checkpoint and metrics stay byte-identical; exit status 3.
* Signals: SIGTERM / SIGINT checkpoint and exit 0; ``kill -9`` loses at most one chunk and
  ``resume=`` reproduces the uninterrupted run exactly.
* Checkpoints: an unreadable/incomplete newest checkpoint falls back (loudly) to the previous
  one; a checkpoint of another config or env is refused naming the mismatching keys.
* Run directories, matmul precision, and a table of bad inputs (CLI and library) that must fail
  with a clear message before any compile and without touching the disk.

Compiles go through a module-private persistent compilation cache (subprocesses share it), so
each distinct program compiles once.
"""

from __future__ import annotations

import collections
import csv
import dataclasses
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from jax.experimental.compilation_cache import compilation_cache as cc
from omegaconf import OmegaConf

from demoppo_jax import checkpoint as ckpt
from demoppo_jax import demos as demos_lib
from demoppo_jax import envs
from demoppo_jax import train as train_lib
from demoppo_jax.config import ConfigError, LfDConfig, PPOConfig, TrainConfig
from demoppo_jax.envs.probe import ProbeReach
from demoppo_jax.experiments import run as run_cli
from demoppo_jax.experiments import schema
from demoppo_jax.experiments.common import UserError, set_precision
from demoppo_jax.guidance import DemoFrames
from demoppo_jax.loop import HEALTH_KEYS, NonFiniteError, first_nonfinite
from demoppo_jax.train import make_train

REPO = Path(run_cli.__file__).parents[1]
CONF = str((Path(run_cli.__file__).parent / "conf").absolute())
BASE = ["env=probe_reach", "preset=tiny", "logging.progress=false", "logging.tensorboard=false",
        "compilation_cache_dir=null",
        "logging.plot=false", "epochs_per_chunk=2", "num_eval_envs=2"]  # fmt: skip
STEPS_PER_EPOCH = 32  # preset=tiny: 2 envs x 16 steps
CHUNK = 2  # epochs per chunk


# ----- helpers ---------------------------------------------------------------------------------
def _compose(overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose("config", overrides=overrides)


def _train(overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("config", overrides=overrides)
        return run_cli.train(cfg, overrides=overrides)


def _rows(run_dir: Path) -> list[dict]:
    with (run_dir / "metrics.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def _epochs(run_dir: Path) -> list[int]:
    return [int(r["epoch"]) for r in _rows(run_dir)]


def _snapshot(root: Path) -> dict[str, str]:
    """Every path under ``root`` -> content hash ('dir' for directories)."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        out[rel] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def _same_rows(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b), (len(a), len(b))
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k in ra:
            assert ra[k] == rb[k], (ra["epoch"], ra["run"], k, ra[k], rb[k])


def _abstract(run_dir: Path):
    trainer = make_train(ckpt.read_config(run_dir))
    return jax.eval_shape(trainer.init_runs, trainer.run_keys(), trainer.run_ratios())


@pytest.fixture(scope="module", autouse=True)
def compile_cache(tmp_path_factory):
    """A persistent compilation cache private to this module (restored afterwards)."""
    d = tmp_path_factory.mktemp("jax_cache")
    keys = ("jax_compilation_cache_dir", "jax_persistent_cache_min_compile_time_secs",
            "jax_persistent_cache_min_entry_size_bytes")  # fmt: skip
    old = {k: getattr(jax.config, k) for k in keys}
    jax.config.update("jax_compilation_cache_dir", str(d))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    cc.reset_cache()
    yield d
    for k, v in old.items():
        jax.config.update(k, v)
    cc.reset_cache()


@pytest.fixture(scope="module")
def base_run(tmp_path_factory):
    """A finished 8-epoch run (4 chunks; checkpoints 4, 6, 8 kept). Tests copy it before use."""
    d = tmp_path_factory.mktemp("runs") / "base"
    s = _train(BASE + ["total_steps=256", f"logging.run_dir={d}"])
    assert s["exit_code"] == 0 and ckpt.checkpoint_steps(d) == [4, 6, 8]
    return d


def _copy_run(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    cfg = OmegaConf.load(dst / "config.yaml")  # the copy is its own run
    cfg.logging.run_dir = str(dst)
    OmegaConf.save(cfg, dst / "config.yaml")
    return dst


# ----- 1. NaN guard ----------------------------------------------------------------------------
class ProbeNaN(ProbeReach):
    """probe_reach whose observation turns NaN from env step ``nan_after`` on, but only in the
    envs whose reset draws ``u < nan_below`` (so the test can poison exactly one vmapped seed).
    Episodes are long enough (200 steps) that no auto-reset happens during the test."""

    def __init__(self, action_size: int, nan_after: int, nan_below: float):
        super().__init__(action_size)
        self.nan_after, self.nan_below = nan_after, nan_below

    def reset(self, rng):
        s = super().reset(rng)
        u = jax.random.uniform(jax.random.fold_in(rng, 7))
        return s.replace(info={**s.info, "t": jnp.zeros((), jnp.int32), "u": u})

    def step(self, state, action):
        s = super().step(state.replace(info={"rng": state.info["rng"]}), action)
        t = state.info["t"] + 1
        bad = (state.info["u"] < self.nan_below) & (t >= self.nan_after)
        return s.replace(obs=jnp.where(bad, jnp.nan, s.obs),
                         info={**s.info, "t": t, "u": state.info["u"]})  # fmt: skip


if "probe_nan" not in envs.names():
    envs.register(
        "probe_nan",
        lambda action_size, nan_after, nan_below: ProbeNaN(action_size, nan_after, nan_below),
        # epoch e covers env steps (e-1)*16 .. e*16: obs after step 65 is the first NaN -> epoch 5
        lambda: {"episode_length": 200, "action_size": 2, "nan_after": 65, "nan_below": 0.0},
        description="test-only: probe_reach with NaN observations after 64 steps",
    )

NAN_BASE = [o for o in BASE if not o.startswith("num_eval_envs")] + [
    "env.name=probe_nan", "seeds=2", "num_eval_envs=0"]  # fmt: skip


@pytest.fixture(scope="module")
def nan_overrides():
    """Overrides that poison exactly one of the two seeds, and that run's index."""
    config = schema.to_train_config(_compose(NAN_BASE))
    trainer = make_train(config)
    u = np.asarray(trainer.init_runs(trainer.run_keys(), trainer.run_ratios()).env_state.info["u"])
    mins = u.min(axis=1)  # [runs]: the smallest draw among each run's envs
    bad = int(np.argmin(mins))
    threshold = float(mins.mean())  # above the bad run's min, below the other run's
    assert (u[bad] < threshold).any() and (u[1 - bad] >= threshold).all()
    return NAN_BASE + [f"+env.overrides.nan_below={threshold!r}"], bad


def test_first_nonfinite_names_cause_run_seed_and_ratio():
    m = {k: np.ones((4, 3)) for k in HEALTH_KEYS}
    m["health/finite_params"][3, 1] = 0  # an update blown up by ...
    m["health/finite_obs"][3, 1] = 0  # ... a NaN observation in the same epoch
    m["health/finite_loss"][1, 2] = 0  # a later epoch: not the first
    cfg = TrainConfig(env="probe_reach", seeds=2, seed=10, lfd_sweep=(0.0, 0.5))
    err = first_nonfinite(m, 6, cfg)
    assert (err.epoch, err.run, err.quantity, err.seed, err.lfd_ratio) == (
        8, 3, "health/finite_obs", 11, 0.5)  # fmt: skip
    msg = str(err)
    assert "epoch 8" in msg and "run 3 (seed 11, lfd ratio 0.5)" in msg and "observations" in msg
    assert first_nonfinite({k: np.ones((2, 2)) for k in HEALTH_KEYS}, 0) is None
    assert isinstance(first_nonfinite(m, 0), NonFiniteError)  # no config: run index only


def test_nan_stops_the_run_and_keeps_last_good_checkpoint(nan_overrides, tmp_path, capsys,
                                                          monkeypatch):  # fmt: skip
    """Policy: a NaN in ANY vmapped run stops the whole job; every run's results up to the last
    good chunk (metrics.csv rows, checkpoint) are kept intact; exit status 3. (The env's NaN
    observations stand in for one the divergence guard cannot catch, so the guard is off.)"""
    ov, bad = nan_overrides
    ov = ov + ["env.diverged_obs_limit=null"]
    good = 1 - bad
    # 4 clean epochs (the NaN starts at epoch 5), then continue into the NaN via the real CLI
    d = tmp_path / "nan"
    assert _train(ov + ["total_steps=128", f"logging.run_dir={d}"])["exit_code"] == 0
    clean_rows = _rows(d)
    assert [int(r["epoch"]) for r in clean_rows] == [1, 1, 2, 2, 3, 3, 4, 4]
    before = _snapshot(d)
    capsys.readouterr()
    monkeypatch.setattr(sys, "argv", ["run", f"resume={d}", "total_steps=192"])
    with pytest.raises(SystemExit) as exc:
        run_cli.main()
    assert exc.value.code == 3
    err = capsys.readouterr().err
    assert f"at epoch 5 in run {bad} (seed {bad}, lfd ratio 0)" in err, err
    assert "non-finite observations (health/finite_obs)" in err, err
    assert "checkpoint 4" in err and "untouched" in err, err
    after = _snapshot(d)
    kept = [k for k in before if k.startswith("checkpoints") or k == "metrics.csv"]
    assert kept and {k: after.get(k) for k in kept} == {k: before[k] for k in kept}
    assert {k for k in after if k.startswith("checkpoints")} == {
        k for k in before if k.startswith("checkpoints")}  # fmt: skip
    summary = json.loads((d / "summary.json").read_text())
    assert summary["status"] == "nonfinite" and summary["epochs"] == 4
    assert summary["last_checkpoint"] == 4 and f"run {bad}" in summary["error"]

    # the same job in one go: stops at epoch 5; both seeds' rows equal the clean run's
    d2 = tmp_path / "nan_one_go"
    s = _train(ov + ["total_steps=192", f"logging.run_dir={d2}"])
    assert (s["exit_code"], s["status"], s["epochs"]) == (3, "nonfinite", 4)
    _same_rows(_rows(d2), clean_rows)
    assert ckpt.checkpoint_steps(d2) == [2, 4]
    ab = _abstract(d2)
    st1, _, _ = ckpt.restore(d, ab)
    st2, _, step = ckpt.restore(d2, ab)
    assert step == 4
    for a, b in zip(jax.tree.leaves(st1), jax.tree.leaves(st2), strict=True):
        np.testing.assert_array_equal(a, b)  # the healthy seed's saved state is intact
    assert all(np.isfinite(x[good]).all() for x in jax.tree.leaves(st2.policy_params))


def test_diverged_envs_restart_and_the_run_goes_on(nan_overrides, tmp_path):
    """Default guard: the poisoned envs' episodes end as diverged at step 65 (epoch 5) and
    restart from the reset pool (and again 65 steps later); the job finishes with finite
    parameters and logs the diverged steps of the poisoned run only."""
    ov, bad = nan_overrides
    d = tmp_path / "diverged"
    s = _train(ov + ["total_steps=256", f"logging.run_dir={d}"])
    assert (s["exit_code"], s["status"], s["epochs"]) == (0, "done", 8), s
    rows = _rows(d)
    div = {(int(r["epoch"]), int(r["run"])): float(r["health/diverged_steps"]) for r in rows}
    assert [div[e, bad] > 0 for e in range(1, 9)] == [False] * 4 + [True] + [False] * 3
    assert all(div[e, 1 - bad] == 0 for e in range(1, 9))
    assert all(float(r["health/finite_obs"]) == 1 and float(r["health/finite_loss"]) == 1
               for r in rows)  # fmt: skip
    assert all(np.isfinite(float(r["env/reward_reach"])) for r in rows)  # diverged steps left out
    st, _, _ = ckpt.restore(d, _abstract(d))
    assert all(np.isfinite(x).all() for x in jax.tree.leaves(st.policy_params))


def test_env_metrics_leave_out_diverged_steps():
    """env/<name>: the mean over the epoch's non-diverged steps of each per-env scalar metric."""
    traj = types.SimpleNamespace(
        diverged=jnp.array([[0.0, 1.0], [0.0, 0.0]]),
        metrics={"m": jnp.array([[1.0, jnp.nan], [3.0, 5.0]]), "vector": jnp.ones((2, 2, 3)),
                 "flag": jnp.array([[True, True], [False, True]])},
    )  # fmt: skip
    got = {k: float(v) for k, v in train_lib.env_metrics(traj).items()}
    assert got == {"env/m": 3.0, "env/flag": pytest.approx(2 / 3)}


# ----- 2. signals and kill -9 ------------------------------------------------------------------
def _spawn(args: list[str], cache: Path, log: Path) -> subprocess.Popen:
    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONUNBUFFERED="1",
               JAX_COMPILATION_CACHE_DIR=str(cache),
               JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0")  # fmt: skip
    with log.open("w") as f:
        return subprocess.Popen([sys.executable, "-m", "experiments.run", *args], cwd=REPO,
                                env=env, stdout=f, stderr=subprocess.STDOUT)  # fmt: skip


def _complete_rows(run_dir: Path) -> int:
    try:
        text = (run_dir / "metrics.csv").read_text()
    except FileNotFoundError:
        return 0
    return max(0, text.count("\n") - 1)  # lines finished so far, minus the header


def _wait_rows(proc: subprocess.Popen, run_dir: Path, n: int, log: Path, timeout: float = 120):
    deadline = time.monotonic() + timeout
    while _complete_rows(run_dir) < n:
        assert proc.poll() is None, f"run exited early ({proc.returncode}):\n{log.read_text()}"
        assert time.monotonic() < deadline, f"no progress:\n{log.read_text()}"
        time.sleep(0.02)


def _finish(proc: subprocess.Popen, log: Path, timeout: float = 60) -> int:
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError(f"did not exit after the signal:\n{log.read_text()}") from None


def _run(args: list[str], run_dir: Path, cache: Path, log: Path) -> dict:
    """A whole run in a fresh process (exit 0); its summary.json."""
    p = _spawn(args, cache, log)
    assert _finish(p, log, timeout=300) == 0, log.read_text()
    return json.loads((run_dir / "summary.json").read_text())


def test_signals_and_kill9_lose_nothing_and_resume_exactly(base_run, compile_cache, tmp_path):
    d = tmp_path / "long"
    long_run = BASE + ["total_steps=100000000", f"logging.run_dir={d}"]  # would run for hours

    # SIGTERM: final checkpoint == last logged epoch, exit 0, status "interrupted"
    log = tmp_path / "a.log"
    p = _spawn(long_run, compile_cache, log)
    _wait_rows(p, d, 2 * CHUNK, log)
    p.send_signal(signal.SIGTERM)
    assert _finish(p, log) == 0, log.read_text()
    e1 = _epochs(d)
    assert e1 == list(range(1, e1[-1] + 1)) and ckpt.checkpoint_steps(d)[-1] == e1[-1]
    summary = json.loads((d / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["epochs"] == e1[-1]
    assert f"signal {int(signal.SIGTERM)}" in log.read_text()

    # resume= continues from it; SIGINT behaves the same
    log = tmp_path / "b.log"
    p = _spawn([f"resume={d}"], compile_cache, log)
    _wait_rows(p, d, e1[-1] + 2 * CHUNK, log)
    p.send_signal(signal.SIGINT)
    assert _finish(p, log) == 0, log.read_text()
    assert f"from epoch {e1[-1]} (checkpoint {e1[-1]})" in log.read_text()
    e2 = _epochs(d)
    assert e2 == list(range(1, e2[-1] + 1)) and e2[-1] > e1[-1]
    assert ckpt.checkpoint_steps(d)[-1] == e2[-1]
    assert json.loads((d / "summary.json").read_text())["status"] == "interrupted"

    # kill -9 mid-run (maybe mid-checkpoint): at most the chunk after the last checkpoint is lost
    log = tmp_path / "c.log"
    p = _spawn([f"resume={d}"], compile_cache, log)
    _wait_rows(p, d, e2[-1] + 2 * CHUNK, log)
    p.kill()
    assert p.wait(30) == -signal.SIGKILL
    last_ckpt = ckpt.checkpoint_steps(d)[-1]
    lines = (d / "metrics.csv").read_text().split("\n")[1:-1]  # finished lines only
    logged = [int(line.split(",", 1)[0]) for line in lines]
    assert last_ckpt > e2[-1] and 0 <= max(logged) - last_ckpt <= CHUNK, (last_ckpt, logged[-3:])

    # resume to a fixed length == an uninterrupted run of that length (all columns, every epoch),
    # every row from a fresh process as the interrupted ones (none from this test process)
    total = (last_ckpt + 2 * CHUNK) * STEPS_PER_EPOCH
    s = _run([f"resume={d}", f"total_steps={total}"], d, compile_cache, tmp_path / "d.log")
    assert s["status"] == "done" and s["epochs"] == last_ckpt + 2 * CHUNK
    assert not [p for p in (d / "checkpoints").iterdir() if "orbax-checkpoint-tmp" in p.name]
    ref = tmp_path / "uninterrupted"
    ref_args = BASE + [f"total_steps={total}", f"logging.run_dir={ref}"]
    assert _run(ref_args, ref, compile_cache, tmp_path / "e.log")["status"] == "done"
    _same_rows(_rows(d), _rows(ref))


def test_a_signal_during_the_first_compile_stops_at_once(tmp_path):
    """Before the first chunk there is nothing new to save: SIGTERM ends the run within seconds
    (not after the compile, a chunk and an evaluation), says so, and leaves no metrics row."""
    d = tmp_path / "early"
    log = tmp_path / "early.log"
    p = _spawn(BASE + ["total_steps=100000000", f"logging.run_dir={d}"], tmp_path / "cache", log)
    deadline = time.monotonic() + 120
    while "compiling the training chunk" not in log.read_text():
        assert p.poll() is None and time.monotonic() < deadline, log.read_text()
        time.sleep(0.01)
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    assert _finish(p, log, timeout=30) == 128 + signal.SIGTERM, log.read_text()
    assert time.monotonic() - t0 < 10
    text = log.read_text()
    assert f"signal {int(signal.SIGTERM)} before the first chunk finished: stopping now" in text
    assert _complete_rows(d) == 0


def test_ctrl_c_through_a_closed_pipe_still_shuts_down_gracefully(
    base_run, compile_cache, tmp_path
):
    """`experiments.run ... | tee log` and Ctrl-C: tee dies first, then every write to stdout
    fails; the run still checkpoints, writes its metrics and summary, and exits 0."""
    d = tmp_path / "piped"
    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONUNBUFFERED="1",
               JAX_COMPILATION_CACHE_DIR=str(compile_cache),
               JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0")  # fmt: skip
    args = [*BASE, "total_steps=100000000", "logging.progress=true", f"logging.run_dir={d}"]
    p = subprocess.Popen([sys.executable, "-m", "experiments.run", *args], cwd=REPO, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)  # fmt: skip
    log = tmp_path / "none.log"
    log.write_text("(stdout was the closed pipe)")
    _wait_rows(p, d, 2 * CHUNK, log)
    p.stdout.close()  # the reader (tee) is gone
    p.send_signal(signal.SIGINT)
    assert _finish(p, log) == 0
    e = _epochs(d)
    assert e == list(range(1, e[-1] + 1)) and ckpt.checkpoint_steps(d)[-1] == e[-1]
    summary = json.loads((d / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["epochs"] == e[-1]


def test_signal_after_the_checkpoint_decision_still_checkpoints(tmp_path, monkeypatch):
    """checkpoint_every=1000: only the interrupt can trigger a save. The signal lands in the
    progress-bar update, after on_chunk decided not to save: the final save must still happen."""
    import tqdm

    calls = {"n": 0}
    update = tqdm.tqdm.update

    def update_and_signal(self, n=1):
        calls["n"] += 1
        if calls["n"] == 2:
            os.kill(os.getpid(), signal.SIGINT)
        return update(self, n)

    monkeypatch.setattr(tqdm.tqdm, "update", update_and_signal)
    before = signal.getsignal(signal.SIGINT)  # SIG_IGN when pytest runs as a background job
    d = tmp_path / "run"
    ov = [o for o in BASE if o != "logging.progress=false"] + [
        "logging.progress=true", "logging.checkpoint_every=1000", "total_steps=100000000",
        f"logging.run_dir={d}"]  # fmt: skip
    s = _train(ov)
    assert (s["exit_code"], s["status"], s["epochs"], s["last_checkpoint"]) == (
        0, "interrupted", 2 * CHUNK, 2 * CHUNK)  # fmt: skip
    assert ckpt.checkpoint_steps(d) == [2 * CHUNK] and _epochs(d)[-1] == 2 * CHUNK
    assert signal.getsignal(signal.SIGINT) is before  # handlers restored


def test_time_limit_stops_after_a_chunk_checkpointed_and_resumes(tmp_path, capsys):
    d = tmp_path / "run"
    ov = BASE + ["total_steps=256", f"logging.run_dir={d}", "time_limit_s=1e-6"]
    s = _train(ov)  # any chunk takes longer than a microsecond: stop after the first
    assert (s["exit_code"], s["status"], s["epochs"], s["last_checkpoint"]) == (
        0, "time_limit", CHUNK, CHUNK)  # fmt: skip
    assert ckpt.checkpoint_steps(d) == [CHUNK] and _epochs(d)[-1] == CHUNK
    assert f"resume={d}" in capsys.readouterr().out
    s = _train(BASE + [f"resume={d}", "time_limit_s=3600"])  # a new budget for the rest
    assert (s["exit_code"], s["status"], s["epochs"]) == (0, "done", 256 // STEPS_PER_EPOCH)
    for bad in ("0", "-5"):
        with pytest.raises(UserError, match=f"time_limit_s must be > 0 seconds .*got {bad}"):
            _train(BASE + [f"logging.run_dir={tmp_path / 'bad'}", f"time_limit_s={bad}"])
    assert not (tmp_path / "bad").exists()


def test_orbax_tmp_dirs_are_ignored_and_cleaned(base_run, tmp_path):
    d = _copy_run(base_run, tmp_path / "run")
    tmp = d / "checkpoints" / "10.orbax-checkpoint-tmp-1700000000123456"  # a killed save
    (tmp / "state").mkdir(parents=True)
    (tmp / "state" / "junk").write_bytes(b"\0" * 10)
    assert ckpt.checkpoint_steps(d) == [4, 6, 8]
    _, progress, step = ckpt.restore(d, _abstract(d))
    assert step == 8 and progress["epoch"] == 8
    assert ckpt.read_config(d).env == "probe_reach"
    ckpt.Checkpointer(d).close()  # the next writer (a resumed run) removes the leftover
    assert not tmp.exists() and ckpt.checkpoint_steps(d) == [4, 6, 8]


# ----- 3. checkpoints: fallback and config mismatch --------------------------------------------
def _delete_file(step_dir: Path) -> None:
    # an incomplete checkpoint: its array data missing (without only its _METADATA it still
    # restores, from the data and the restore targets' shapes)
    shutil.rmtree(step_dir / "state" / "d")


def _garble(step_dir: Path) -> None:
    for f in (step_dir / "state" / "d").iterdir():  # the array data: flip bits
        b = bytearray(f.read_bytes())
        for i in range(0, len(b), 7):
            b[i] ^= 0x5A
        f.write_bytes(bytes(b))


@pytest.mark.parametrize("damage", [_delete_file, _garble], ids=["incomplete", "garbled"])
def test_unreadable_newest_checkpoint_falls_back(base_run, tmp_path, capsys, damage):
    d = _copy_run(base_run, tmp_path / "run")
    damage(d / "checkpoints" / "8")
    with (d / "metrics.csv").open("a") as f:
        f.write("9,288,0,0,0.0,0.1")  # a half-written row (kill -9 during an append)
    good6 = {k: v for k, v in _snapshot(d).items() if k.startswith("checkpoints/6")}
    capsys.readouterr()
    s = _train([f"resume={d}", "total_steps=256"])
    out = capsys.readouterr()
    assert "checkpoint 8" in out.err and "unreadable or incomplete" in out.err, out.err
    assert "resuming from the older checkpoint 6" in out.err and "8.unreadable" in out.err
    assert f"resuming {d} from epoch 6 (checkpoint 6)" in out.out
    # rows after epoch 6 (and the half row) were dropped, then recomputed identically
    assert s["exit_code"] == 0 and s["epochs"] == 8
    _same_rows(_rows(d), _rows(base_run))
    assert ckpt.checkpoint_steps(d) == [4, 6, 8] and (d / "checkpoints" / "8.unreadable").is_dir()
    assert {k: v for k, v in _snapshot(d).items() if k.startswith("checkpoints/6")} == good6
    _, progress, step = ckpt.restore(d, _abstract(d))  # the rewritten 8 is readable
    assert step == 8 and progress["epoch"] == 8


def _edit_yaml(key, value):
    def edit(d: Path):
        cfg = OmegaConf.load(d / "config.yaml")
        OmegaConf.update(cfg, key, value)
        OmegaConf.save(cfg, d / "config.yaml")

    return edit


def _edit_checkpoint_config(d: Path):
    for f in (d / "checkpoints").glob("*/config/metadata"):
        c = json.loads(f.read_text())
        c["ppo"]["gamma"] = 0.9
        f.write_text(json.dumps(c))


MISMATCH = [
    ("override env", None, ["env=probe_value"], "env.name: saved='probe_reach'"),
    ("override lfd.ratio", None, ["lfd.ratio=0.2"], "lfd.ratio: saved=0.0 requested=0.2"),
    ("edited lfd.ratio", _edit_yaml("lfd.ratio", 0.2), [], "lfd.ratio: saved=0.0 now=0.2"),
    ("edited env", _edit_yaml("env.name", "probe_value"), [], "env: saved='probe_reach'"),
    ("edited gamma", _edit_yaml("ppo.gamma", 0.95), [], "ppo.gamma: saved=0.99 now=0.95"),
    ("checkpoint config", _edit_checkpoint_config, [], "ppo.gamma: saved=0.9 now=0.99"),
]


@pytest.mark.parametrize(
    "edit,extra,match", [m[1:] for m in MISMATCH], ids=[m[0] for m in MISMATCH]
)
def test_checkpoint_of_another_config_is_refused(base_run, tmp_path, edit, extra, match):
    d = _copy_run(base_run, tmp_path / "run")
    if edit is not None:
        edit(d)
    before = _snapshot(tmp_path)
    with pytest.raises(UserError, match="mismatching keys") as exc:
        _train([f"resume={d}", *extra])
    assert match in str(exc.value), str(exc.value)
    assert _snapshot(tmp_path) == before


# ----- 4. run directories ----------------------------------------------------------------------
def test_overwrite_replaces_the_old_run(base_run, tmp_path):
    d = _copy_run(base_run, tmp_path / "run")
    s = _train(BASE + ["total_steps=128", f"logging.run_dir={d}", "overwrite=true"])
    assert s["exit_code"] == 0 and s["epochs"] == 4
    assert _epochs(d) == [1, 2, 3, 4] and ckpt.checkpoint_steps(d) == [2, 4]
    _same_rows(_rows(d), _rows(base_run)[:4])  # same seed: the same first 4 epochs


DiskUsage = collections.namedtuple("DiskUsage", "total used free")


@pytest.mark.parametrize("resume", [False, True], ids=["new", "resume"])
def test_full_disk_fails_early(base_run, tmp_path, monkeypatch, resume):
    d = _copy_run(base_run, tmp_path / "old")
    monkeypatch.setattr(run_cli.shutil, "disk_usage", lambda p: DiskUsage(2**40, 2**40, 5 << 20))
    before = _snapshot(tmp_path)
    args = [f"resume={d}"] if resume else BASE + [f"logging.run_dir={tmp_path / 'new'}"]
    with pytest.raises(UserError, match=r"only 5 MiB free on the disk of .*at least 200 MiB"):
        _train(args)
    assert _snapshot(tmp_path) == before


# ----- 5. matmul precision ---------------------------------------------------------------------
@pytest.fixture
def restore_precision(monkeypatch):
    old = jax.config.jax_default_matmul_precision
    monkeypatch.setenv("JAX_DEFAULT_MATMUL_PRECISION", "highest")  # set_precision exports it
    yield
    jax.config.update("jax_default_matmul_precision", old)


def _dot_hlo() -> str:
    x = jnp.ones((4, 4), jnp.float32)
    return jax.jit(jnp.dot).lower(x, x).as_text()


def test_set_precision_applies_to_compiled_matmuls(restore_precision):
    set_precision("highest")
    assert jax.config.jax_default_matmul_precision == "highest"
    assert "HIGHEST" in _dot_hlo()
    set_precision("default")
    assert jax.config.jax_default_matmul_precision == "default"
    assert "HIGHEST" not in _dot_hlo()
    with pytest.raises(UserError, match="matmul_precision.*'fast'"):
        set_precision("fast")
    assert jax.config.jax_default_matmul_precision == "default"  # unchanged


def test_train_runs_at_highest_precision(tmp_path, restore_precision):
    jax.config.update("jax_default_matmul_precision", "bfloat16")
    s = _train(BASE + ["total_steps=64", f"logging.run_dir={tmp_path / 'run'}"])
    assert s["exit_code"] == 0
    assert jax.config.jax_default_matmul_precision == "highest"  # the schema default
    assert OmegaConf.load(tmp_path / "run" / "config.yaml").matmul_precision == "highest"


# ----- 6. bad inputs: clear errors before any compile, nothing written ------------------------
@pytest.fixture
def compiles():
    """Counts lowerings and backend compiles while the test body runs."""
    seen = []
    events = ("/jax/core/compile/jaxpr_to_mlir_module_duration",
              "/jax/core/compile/backend_compile_duration")  # fmt: skip

    def listener(event, _secs, **kw):
        if event in events:
            seen.append((event, kw.get("fun_name")))

    jax.monitoring.register_event_duration_secs_listener(listener)
    yield seen
    jax.monitoring.unregister_event_duration_listener(listener)


def test_compile_counter_sees_compiles(compiles):
    """Sanity check of the fixture the bad-input tests rely on."""
    jax.jit(lambda x: x * 3.0 + 1.0)(jnp.arange(5.0))
    assert compiles


def _reach_dataset(env="probe_reach", obs=2, act=2, n=64):
    rng = np.random.default_rng(0)
    o = rng.uniform(-0.8, 0.8, (n, obs)).astype(np.float32)
    return demos_lib.from_arrays(o, rng.uniform(-0.8, 0.8, (n, obs)).astype(np.float32),
                                 rng.uniform(-0.8, 0.8, (n, act)).astype(np.float32),
                                 np.ones(n, np.float32), np.zeros(n, bool), env=env)  # fmt: skip


def _files(root: Path) -> dict[str, Path]:
    """Bad (and one good) demo files and run directories under ``root``."""
    root.mkdir(parents=True, exist_ok=True)
    f = {"good": demos_lib.save(_reach_dataset(), root / "good.npz")}
    f["other_env"] = demos_lib.save(_reach_dataset("probe_value", 2, 1), root / "value.npz")
    f["wide"] = demos_lib.save(_reach_dataset(obs=3, act=3), root / "wide.npz")
    f["garbled"] = root / "garbled.npz"
    f["garbled"].write_bytes(bytes(np.random.default_rng(1).integers(0, 256, 4096, np.uint8)))
    f["truncated"] = root / "truncated.npz"
    f["truncated"].write_bytes(f["good"].read_bytes()[: f["good"].stat().st_size // 2])
    f["empty"] = root / "empty.npz"
    f["empty"].write_bytes(b"")
    f["npy"] = root / "array.npz"
    with f["npy"].open("wb") as fh:
        np.save(fh, np.zeros(3))
    f["text"] = root / "notes.npz"
    f["text"].write_text("obs,action\n1,2\n")
    f["dir"] = root / "a_dir.npz"
    f["dir"].mkdir()
    f["file"] = root / "plain_file"
    f["file"].write_text("not a directory")
    for name, text in (("no_ckpt", None), ("empty_cfg", ""), ("garbled_cfg", "env: [a: b\n")):
        f[name] = root / name  # no_ckpt: a run killed before its first checkpoint
        f[name].mkdir()
        (f[name] / "config.yaml").write_text(text if text is not None else OmegaConf.to_yaml(
            _compose(BASE + [f"logging.run_dir={f[name]}"])))  # fmt: skip
    return f


def _garble_configs(d: Path) -> Path:
    for f in (d / "checkpoints").glob("*/config/metadata"):
        f.write_text('{"env": "probe_reach", "ppo": {')
    return d


def _lib_cases():
    reach = TrainConfig(env="probe_reach", ppo=PPOConfig(num_envs=2, unroll_length=16))
    rp = lambda **kw: dataclasses.replace(reach, **kw)  # noqa: E731
    ppo = lambda **kw: rp(ppo=dataclasses.replace(reach.ppo, **kw))  # noqa: E731
    lfd = lambda **kw: rp(lfd=LfDConfig(**kw))  # noqa: E731
    small = DemoFrames(*(np.zeros((8, 3)),) * 3, np.zeros(8), np.zeros(8))  # obs/act width 3
    c = [  # (id, fn(files, run_dir, abstract), error type, message regex)
        (
            "make:unknown env",
            lambda f, d, a: make_train(rp(env="nope")),
            ValueError,
            "unknown environment 'nope'; valid names: .*probe_reach",
        ),
        (
            "make:seeds<0",
            lambda f, d, a: make_train(rp(seeds=-1)),
            ConfigError,
            "seeds must be an integer >= 1, got -1",
        ),
        (
            "make:seeds bool",
            lambda f, d, a: make_train(rp(seeds=True)),
            ConfigError,
            r"seeds must be an integer, got True \(bool\)",
        ),
        (
            "make:total_steps float",
            lambda f, d, a: make_train(rp(total_steps=1.5)),
            ConfigError,
            r"total_steps must be an integer, got 1.5",
        ),
        (
            "make:total_steps=0",
            lambda f, d, a: make_train(rp(total_steps=0)),
            ConfigError,
            "total_steps must be an integer >= 1, got 0",
        ),
        (
            "make:num_envs<0",
            lambda f, d, a: make_train(ppo(num_envs=-4)),
            ConfigError,
            "ppo.num_envs must be an integer >= 1, got -4",
        ),
        (
            "make:policy_lr str",
            lambda f, d, a: make_train(ppo(policy_lr="3e-4")),
            ConfigError,
            r"ppo.policy_lr must be a finite number, got '3e-4' \(str\)",
        ),
        (
            "make:gamma nan",
            lambda f, d, a: make_train(ppo(gamma=float("nan"))),
            ConfigError,
            "ppo.gamma must be a finite number, got nan",
        ),
        (
            "make:hidden empty",
            lambda f, d, a: make_train(ppo(policy_hidden=())),
            ConfigError,
            r"ppo.policy_hidden must be a non-empty list of positive widths, got \(\)",
        ),
        (
            "make:normalize str",
            lambda f, d, a: make_train(ppo(normalize_observations="no")),
            ConfigError,
            "ppo.normalize_observations must be true or false, got 'no'",
        ),
        (
            "make:ratio>1",
            lambda f, d, a: make_train(lfd(ratio=1.5)),
            ConfigError,
            r"lfd.ratio must be in \[0, 1\], got 1.5",
        ),
        (
            "make:ratio str",
            lambda f, d, a: make_train(lfd(ratio="0.2")),
            ConfigError,
            "lfd.ratio must be a finite number, got '0.2'",
        ),
        (
            "make:sweep out of range",
            lambda f, d, a: make_train(rp(lfd_sweep=(0.0, 2.0))),
            ConfigError,
            r"lfd_sweep values must be numbers in \[0, 1\], got 2.0",
        ),
        (
            "make:eval envs<0",
            lambda f, d, a: make_train(rp(num_eval_envs=-1)),
            ConfigError,
            "num_eval_envs must be an integer >= 0, got -1",
        ),
        (
            "make:demos path obj",
            lambda f, d, a: make_train(lfd(ratio=0.2, demos=f["good"])),
            ConfigError,
            "lfd.demos must be a string, got PosixPath",
        ),
        (
            "make:lfd without demos",
            lambda f, d, a: make_train(lfd(ratio=0.2)),
            ValueError,
            r"lfd.ratio > 0 needs demonstrations",
        ),
        (
            "make:demo width",
            lambda f, d, a: make_train(lfd(ratio=0.2), demos=small),
            ValueError,
            "demonstrations have obs/action sizes 3/3 but the env has 2/2",
        ),
        (
            "validate:clusters>batch",
            lambda f, d, a: lfd(ratio=0.2, num_clusters=64).validate(),
            ConfigError,
            "lfd.num_clusters = 64 is larger than the points K-means sees",
        ),
        (
            "validate:clusters>max points",
            lambda f, d, a: lfd(num_clusters=10**5).validate(),
            ConfigError,
            r"lfd.num_clusters = 100000 is larger .*\(lfd.kmeans_max_points 8192\)",
        ),
        (
            "envs.make:unknown",
            lambda f, d, a: envs.make("hoppr"),
            ValueError,
            "unknown environment 'hoppr'",
        ),
        (
            "envs.make:bad key",
            lambda f, d, a: envs.make("probe_reach", bogus=1),
            ValueError,
            r"unknown config key\(s\) \['bogus'\] for environment 'probe_reach'",
        ),
        (
            "envs.make:episode_length=0",
            lambda f, d, a: envs.make("probe_reach", episode_length=0),
            ValueError,
            "episode_length must be >= 1, got 0",
        ),
        (
            "set_precision:bad",
            lambda f, d, a: set_precision("fp8"),
            UserError,
            "matmul_precision must be one of .*got 'fp8'",
        ),
    ]
    load = demos_lib.load
    E = demos_lib.DemoDatasetError
    c += [
        (
            "demos:missing",
            lambda f, d, a: load(f["good"].with_name("nope.npz")),
            E,
            "nope.npz: demo file not found",
        ),
        ("demos:directory", lambda f, d, a: load(f["dir"]), E, "a_dir.npz: not a regular file"),
        ("demos:empty", lambda f, d, a: load(f["empty"]), E, r"empty.npz: .*empty \(0 bytes\)"),
        (
            "demos:garbled",
            lambda f, d, a: load(f["garbled"]),
            E,
            r"garbled.npz: not a demo dataset: the bytes are not an .npz",
        ),
        (
            "demos:truncated",
            lambda f, d, a: load(f["truncated"]),
            E,
            r"truncated.npz: not a valid .npz archive \(truncated or corrupted",
        ),
        ("demos:npy", lambda f, d, a: load(f["npy"]), E, r"array.npz: .*single .npy array"),
        ("demos:text", lambda f, d, a: load(f["text"]), E, "notes.npz: not a demo dataset"),
        (
            "demos:wrong env",
            lambda f, d, a: load(f["other_env"], env="probe_reach"),
            E,
            "value.npz: dataset is for env 'probe_value', expected 'probe_reach'",
        ),
        (
            "demos:wrong width",
            lambda f, d, a: load(f["wide"], env="probe_reach", obs_size=2),
            E,
            "wide.npz: obs_size mismatch: expected 2 .* found 3",
        ),
    ]
    CE = ckpt.CheckpointError
    c += [
        (
            "ckpt:restore missing dir",
            lambda f, d, a: ckpt.restore(d.parent / "nope", a),
            CE,
            "no checkpoint found in .*nope/checkpoints",
        ),
        (
            "ckpt:restore a file",
            lambda f, d, a: ckpt.restore(f["file"], a),
            CE,
            "no checkpoint found in .*plain_file/checkpoints",
        ),
        (
            "ckpt:restore no ckpt",
            lambda f, d, a: ckpt.restore(f["no_ckpt"], a),
            CE,
            "no checkpoint found in .*no_ckpt/checkpoints",
        ),
        (
            "ckpt:restore bad step",
            lambda f, d, a: ckpt.restore(d, a, step=99),
            CE,
            r"no checkpoint 99 in .*; available: \[4, 6, 8\]",
        ),
        (
            "ckpt:restore wrong tree",
            lambda f, d, a: ckpt.restore(d, {"w": a.policy_params}),
            CE,
            "no readable checkpoint in .*step 8: .*step 4: ",
        ),
        (
            "ckpt:read_config missing",
            lambda f, d, a: ckpt.read_config(f["no_ckpt"]),
            CE,
            "no checkpoint found in .*no_ckpt/checkpoints",
        ),
        (
            "ckpt:read_config unreadable",
            lambda f, d, a: ckpt.read_config(f["bad_cfg"]),
            CE,
            "no readable checkpoint in .*bad_cfg/checkpoints",
        ),
        (
            "ckpt:load_policy missing",
            lambda f, d, a: ckpt.load_policy(d.parent / "nope"),
            CE,
            "no checkpoint found in .*nope/checkpoints",
        ),
        (
            "ckpt:load_policy bad run",
            lambda f, d, a: ckpt.load_policy(d, run=5),
            CE,
            r"run=5 is out of range: .* holds 1 run\(s\)",
        ),
        (
            "ckpt:load_policy bad step",
            lambda f, d, a: ckpt.load_policy(d, step=7),
            CE,
            r"no checkpoint 7 in .*; available: \[4, 6, 8\]",
        ),
    ]
    return c


LIB_CASES = _lib_cases()


@pytest.fixture(scope="module")
def base_abstract(base_run):
    return _abstract(base_run)


@pytest.mark.parametrize(
    "fn,etype,match", [c[1:] for c in LIB_CASES], ids=[c[0] for c in LIB_CASES]
)
def test_bad_library_inputs(base_run, base_abstract, tmp_path, compiles, fn, etype, match):
    files = _files(tmp_path / "files")
    d = _copy_run(base_run, tmp_path / "run")
    files["bad_cfg"] = _garble_configs(_copy_run(base_run, tmp_path / "bad_cfg"))
    abstract = base_abstract
    before = _snapshot(tmp_path)
    compiles.clear()
    with pytest.raises(etype, match=match):
        fn(files, d, abstract)
    assert compiles == []
    assert _snapshot(tmp_path) == before


def _corrupt_all(d: Path) -> Path:
    for s in ckpt.checkpoint_steps(d):
        _delete_file(d / "checkpoints" / str(s))
    return d


LFD = ["lfd.ratio=0.2", "lfd.num_clusters=4"]
CLI_CASES = [  # (id, overrides(files, copy of a finished run, tmp), message regex)
    (
        "demos garbled",
        lambda f, d, t: LFD + [f"lfd.demos={f['garbled']}"],
        "garbled.npz: not a demo dataset",
    ),
    (
        "demos truncated",
        lambda f, d, t: LFD + [f"lfd.demos={f['truncated']}"],
        "truncated.npz: not a valid .npz archive",
    ),
    ("demos empty", lambda f, d, t: LFD + [f"lfd.demos={f['empty']}"], r"empty.npz: .*0 bytes"),
    ("demos dir", lambda f, d, t: LFD + [f"lfd.demos={f['dir']}"], "not a regular file"),
    (
        "demos wrong env",
        lambda f, d, t: LFD + [f"lfd.demos={f['other_env']}"],
        "dataset is for env 'probe_value', expected 'probe_reach'",
    ),
    (
        "demos wrong width",
        lambda f, d, t: LFD + [f"lfd.demos={f['wide']}"],
        "obs_size mismatch: expected 2",
    ),
    ("resume a file", lambda f, d, t: [f"resume={f['file']}"], "no run there"),
    (
        "resume no checkpoint",
        lambda f, d, t: [f"resume={f['no_ckpt']}"],
        "resume=.*no_ckpt: no checkpoint in .*no_ckpt/checkpoints .*overwrite=true",
    ),
    (
        "resume empty config",
        lambda f, d, t: [f"resume={f['empty_cfg']}"],
        r"empty_cfg/config.yaml lacks required key\(s\) \['env.name'\]",
    ),
    (
        "resume garbled config",
        lambda f, d, t: [f"resume={f['garbled_cfg']}"],
        "garbled_cfg/config.yaml is not a valid run config",
    ),
    (
        "resume all corrupt",
        lambda f, d, t: [f"resume={_corrupt_all(d)}"],
        "resume=.*: no readable checkpoint in .*step 8: .*step 6: .*step 4: ",
    ),
    (
        "run_dir under a file",
        lambda f, d, t: [f"logging.run_dir={f['file'] / 'sub'}"],
        "cannot create the run directory .*plain_file/sub: .*plain_file is not a directory",
    ),
]


@pytest.mark.parametrize("extra,match", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_bad_cli_inputs(base_run, tmp_path, compiles, extra, match):
    files = _files(tmp_path / "files")
    d = _copy_run(base_run, tmp_path / "run")
    overrides = extra(files, d, tmp_path)  # may damage the copy, before the snapshot
    if not any(o.startswith(("resume=", "logging.run_dir=")) for o in overrides):
        overrides = [f"logging.run_dir={tmp_path / 'new'}", *overrides]
    if not any(o.startswith("resume=") for o in overrides):
        overrides = BASE + overrides
    before = _snapshot(tmp_path)
    compiles.clear()
    with pytest.raises(UserError, match=match):
        _train(overrides)
    assert compiles == []
    assert _snapshot(tmp_path) == before


# ----- exported policies -------------------------------------------------------------------------
def test_exported_policy_matches_run_and_bad_files_are_named(base_run, tmp_path):
    exp = ckpt.export_policy(base_run, tmp_path / "policy")
    fn_run, _, info_run = ckpt.load_policy(base_run)
    fn_exp, trainer, info_exp = ckpt.load_policy(exp)
    assert info_exp["train_steps"] == info_run["train_steps"] > 0
    obs = jax.random.normal(jax.random.PRNGKey(0), (5, trainer.env.observation_size))
    np.testing.assert_array_equal(np.asarray(fn_run(obs)), np.asarray(fn_exp(obs)))
    # Far smaller than the run (no env state, optimizer states or other checkpoints).
    assert (exp / ckpt.POLICY_FILE).stat().st_size < 100_000

    def bad(name, edit, match):
        d = tmp_path / name
        shutil.copytree(exp, d)
        edit(d)
        before = _snapshot(d)
        with pytest.raises(ckpt.CheckpointError, match=match):
            ckpt.load_policy(d)
        assert _snapshot(d) == before  # loading never writes

    meta = json.loads((exp / ckpt.POLICY_META).read_text())
    wider = json.loads(json.dumps(meta))
    wider["config"]["ppo"]["policy_hidden"] = [7]
    raw = (exp / ckpt.POLICY_FILE).read_bytes()

    def write(name, data):
        return lambda d: (d / name).write_bytes(data if isinstance(data, bytes) else data.encode())

    bad("garbled_json", write(ckpt.POLICY_META, "{not json"),
        r"garbled_json/policy.json is not a readable exported policy")  # fmt: skip
    bad("wrong_format", write(ckpt.POLICY_META, json.dumps({**meta, "format": "other"})),
        r"format 'other', expected 'demoppo-policy'")  # fmt: skip
    bad("truncated", write(ckpt.POLICY_FILE, raw[:50]), r"truncated/policy.msgpack is unreadable")
    bad(
        "shapes", write(ckpt.POLICY_META, json.dumps(wider)), r"shapes/policy.msgpack is unreadable"
    )


def test_evaluate_takes_a_run_dir_or_an_exported_policy(base_run, tmp_path, capsys):
    from demoppo_jax.experiments import evaluate as ev
    from demoppo_jax.experiments.common import run_compose_app

    exp = ckpt.export_policy(base_run, tmp_path / "policy")
    outs = [run_compose_app("evaluate", ev.evaluate, [f"checkpoint={p}", "episodes=3"])
            for p in (base_run, exp)]  # fmt: skip
    assert outs[0]["eval/episode_reward"] == outs[1]["eval/episode_reward"]
    assert np.isfinite(outs[0]["eval/episode_reward"]) and outs[1]["env"] == "probe_reach"
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        run_compose_app("evaluate", ev.evaluate, [f"checkpoint={tmp_path / 'nope'}"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "neither a run directory" in err and "nor an exported policy" in err

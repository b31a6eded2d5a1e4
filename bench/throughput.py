"""Env-steps/s of raw MJX stepping, Brax's PPO and our trainer, in one process on one device.

Parts (``--parts``, all by default):

* ``raw``      jit(lax.scan over T steps of vmap(env.step)) on the unwrapped registered env,
               random uniform actions in [-1, 1]: the ceiling.
* ``wrapped``  the same through ``envs.TrainingEnv`` (time limit, truncation, auto-reset).
* ``brax``     ``brax.training.agents.ppo.train`` on the same env object (``wrap_env=True``),
               steps/s from its ``progress_fn`` timestamps; the first interval (setup +
               compile + one epoch) is reported separately.
* ``ours``     ``demoppo_jax.train.make_train``: AOT ``trainer.chunk.lower(...).compile()``
               time, first call, then the median steady-state chunk time.
* ``lfd``      our trainer with ``lfd.ratio > 0`` (synthetic ``DemoFrames`` unless ``--demos``),
               epoch time LfD on vs off, plus standalone jitted ``kmeans.kmeans`` (obs and
               actions, on the trainer's K-means sample size) and the kmeans method's D_p batch.
* ``seeds``    our trainer with ``seeds=N`` vmapped vs 1 seed (target: N=5 costs <= 2x).
* ``stages``   (opt-in, not in the default) one epoch of our trainer (and of the LfD one when
               ``lfd`` is asked too) timed whole and stage by stage: rollout, normaliser+GAE,
               K-means+D_p, SGD — each a separately compiled program — to find the slow stage.

Presets share one *shape* so Brax and our trainer do the same work per epoch: Brax collects
``batch_size * num_minibatches * unroll_length`` env steps per training step and makes
``num_updates_per_batch`` passes over ``num_minibatches`` minibatches; our epoch collects
``num_envs * unroll_length`` steps, so ``unroll_length(ours) = batch * minibatches *
unroll(brax) / num_envs`` with the same minibatch count and passes (identical env steps and SGD
steps per epoch, identical minibatch size). One Brax "epoch" (between two ``progress_fn``
calls) is set to ``chunk_epochs`` training steps, the same work as one of our chunks. Both
use the preset's network widths and activation.

    python bench/throughput.py --env hopper --preset tiny          # CPU, a few minutes
    python bench/throughput.py --env ant,humanoid --preset brax --json bench.json
    python bench/throughput.py --env inmoov,jaka --num-envs 1024,4096 --preset massive
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import functools
import importlib
import importlib.metadata
import json
import math
import os
import shlex
import statistics
import sys
import time
import traceback
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from demoppo_jax.brax_compat import brax_jax_compat

DEFAULT_PARTS = ("raw", "wrapped", "brax", "ours", "lfd", "seeds")
ALL_PARTS = DEFAULT_PARTS + ("stages",)


# ------------------------------------------------------------------------------------------
# presets


@dataclasses.dataclass(frozen=True)
class Shape:
    """One benchmark workload, in Brax's terms plus what only we have."""

    num_envs: int
    brax_batch_size: int  # Brax batch_size (trajectories of brax_unroll steps per minibatch)
    brax_unroll: int  # Brax unroll_length
    num_minibatches: int
    updates: int  # Brax num_updates_per_batch == our ppo.update_epochs
    chunk_epochs: int  # our epochs per chunk == Brax training steps per progress_fn interval
    raw_unroll: int  # T of the raw-stepping scan
    policy_hidden: tuple[int, ...] = (64, 64)
    value_hidden: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    note: str = ""
    target_kl: float = 0.01  # ours only: KL early stopping (0 = off, as in Brax)

    @property
    def steps_per_epoch(self) -> int:
        return self.brax_batch_size * self.num_minibatches * self.brax_unroll

    @property
    def unroll_length(self) -> int:
        """Our ppo.unroll_length giving the same env steps per epoch as Brax."""
        return self.steps_per_epoch // self.num_envs

    def check(self) -> None:
        if self.steps_per_epoch % self.num_envs:
            raise ValueError(
                f"batch {self.brax_batch_size} * minibatches {self.num_minibatches} * unroll "
                f"{self.brax_unroll} is not a multiple of num_envs {self.num_envs}"
            )

    def with_num_envs(self, n: int) -> Shape:
        """Same per-env unroll (ours and Brax's); Brax's batch_size scaled to match."""
        t = self.unroll_length
        num = n * t
        den = self.num_minibatches * self.brax_unroll
        if num % den:
            raise ValueError(
                f"num_envs {n}: {n} * unroll {t} is not divisible by minibatches "
                f"{self.num_minibatches} * Brax unroll {self.brax_unroll}"
            )
        return dataclasses.replace(self, num_envs=n, brax_batch_size=num // den)


def _brax_ant(note: str) -> Shape:
    # Brax's published Ant: 4096 envs, batch 2048, unroll 5, 32 minibatches, 4 updates;
    # ours: 4096 envs x 80 steps = 327,680 env steps/epoch, 32 minibatches of 10,240, 4 passes.
    return Shape(4096, 2048, 5, 32, 4, 5, 100, (32,) * 4, (256,) * 5, "swish", note, 0.0)


def _brax_humanoid(note: str) -> Shape:
    # Brax's published Humanoid: 2048 envs, batch 1024, unroll 10, 32 minibatches, 8 updates;
    # ours: 2048 envs x 160 steps = 327,680 env steps/epoch, 32 minibatches of 10,240, 8 passes.
    return Shape(2048, 1024, 10, 32, 8, 5, 100, (32,) * 4, (256,) * 5, "swish", note, 0.0)


def preset_shape(preset: str, env_name: str) -> Shape:
    if preset == "tiny":
        # 16 envs x 32 steps = 512 env steps/epoch, 4 minibatches, 2 passes: CPU-sized.
        return Shape(16, 16, 8, 4, 2, 2, 32, note="tiny (CPU smoke size)")
    if preset == "paper":
        # Paper Table 2 / PPOConfig defaults: 4 envs x 1000 steps, full batch, 40 passes.
        return Shape(4, 4, 1000, 1, 40, 2, 1000, note="paper Table 2")
    if preset == "massive":
        # Paper hyperparameters' networks on a GPU-sized batch: 4096 envs x 32 steps.
        return Shape(4096, 1024, 16, 8, 4, 5, 100, note="massive", target_kl=0.0)
    if preset == "brax":
        if "humanoid" in env_name or env_name == "inmoov":
            return _brax_humanoid("Brax published Humanoid settings")
        note = "Brax published Ant settings"
        if env_name != "ant":
            note += f" (no published {env_name} settings; Ant's used)"
        return _brax_ant(note)
    raise ValueError(f"unknown preset {preset!r}")


# ------------------------------------------------------------------------------------------
# timing helpers


def _block(tree) -> None:
    jax.block_until_ready(tree)


def _median(xs: Sequence[float]) -> float:
    return float(statistics.median(xs)) if xs else float("nan")


def _time_aot(jitted, *args) -> tuple[Any, float, float]:
    t0 = time.perf_counter()
    lowered = jitted.lower(*args)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    t2 = time.perf_counter()
    return compiled, t1 - t0, t2 - t1


@dataclasses.dataclass
class Job:
    """A compiled, warmed-up benchmark: ``carry = call(carry)`` is one timed call."""

    label: str
    call: Callable[[Any], Any]
    carry: Any
    finish: Callable[[list[float]], dict]  # row from the timed calls' seconds
    times: list[float] = dataclasses.field(default_factory=list)
    error: str | None = None


def run_interleaved(jobs: list[Job], repeats: int) -> None:
    """Times ``repeats`` calls of every job, round-robin (order rotated each round).

    Interleaving makes the comparisons between rows (wrapper vs raw, LfD on vs off, N seeds
    vs one) see the same machine state: drifting clocks or other processes on a shared host
    hit every job alike instead of whichever happened to run then.
    """
    live = [j for j in jobs if j.error is None]
    for r in range(repeats):
        k = r % len(live) if live else 0
        for job in live[k:] + live[:k]:
            if job.error is not None:
                continue
            try:
                t0 = time.perf_counter()
                job.carry = job.call(job.carry)
                _block(job.carry)
                job.times.append(time.perf_counter() - t0)
            except Exception as e:  # keep timing the others
                traceback.print_exc()
                job.error = f"{type(e).__name__}: {e}"


# ------------------------------------------------------------------------------------------
# env resolution


def resolve_env(name: str, overrides: dict | None = None):
    """Returns (registered env or None, note). Imports ``envs.<name>`` for robot packages."""
    from demoppo_jax import envs

    if name not in envs.names():
        try:
            importlib.import_module(f"envs.{name}")
        except Exception as e:  # a package under construction may not import yet
            return None, f"skipped: import envs.{name} failed: {type(e).__name__}: {e}"
        if name not in envs.names():
            return None, f"skipped: envs.{name} imported but {name!r} is not registered"
    try:
        return envs.make(name, **(overrides or {})), ""
    except Exception as e:
        return None, f"skipped: envs.make({name!r}) failed: {type(e).__name__}: {e}"


# ------------------------------------------------------------------------------------------
# (a) raw stepping


def _scan_steps(step_fn, action_shape: tuple[int, ...], length: int, options=None):
    from demoppo_jax.envs.wrappers import strong

    def run(state, key):
        def body(s, k):
            a = jax.random.uniform(k, action_shape, minval=-1.0, maxval=1.0)
            return jax.tree.map(strong, step_fn(s, a)), None

        state, _ = jax.lax.scan(body, state, jax.random.split(key, length))
        return state

    return jax.jit(run, donate_argnums=0, compiler_options=options)


RAW_MODES = {
    "raw": ("raw {b} step", "unwrapped env, jit(scan(vmap(env.step)))"),
    "wrapped": ("raw {b}+TrainingEnv", "envs.TrainingEnv.step, auto-reset under lax.cond"),
    "wrapped_vmap": (
        "raw {b}+TrainingEnv vmap",
        "TrainingEnv.step inside vmap over a runs axis of 1, as the trainer calls it "
        "(the reset lax.cond becomes a select: reset computed every step)",
    ),
}


def prepare_raw(env, name: str, shape: Shape, repeats: int, mode: str, episode_length: int):
    from demoppo_jax import envs
    from demoppo_jax.envs.wrappers import strong

    n, t, a = shape.num_envs, shape.raw_unroll, env.action_size
    keys = jax.random.split(jax.random.PRNGKey(0), n)
    opts = envs.compiler_options(env)  # what the trainer compiles this env's programs with
    jit = envs.env_jit(env)
    if mode == "raw":
        state = jit(lambda k: jax.tree.map(strong, jax.vmap(env.reset)(k)))(keys)
        step_fn, action_shape = jax.vmap(env.step), (n, a)
    else:
        benv = envs.TrainingEnv(env, episode_length)
        if mode == "wrapped":
            state = jit(benv.reset)(keys)
            step_fn, action_shape = benv.step, (n, a)
        else:
            state = jit(jax.vmap(benv.reset))(keys[None])
            step_fn, action_shape = jax.vmap(benv.step), (1, n, a)
    _block(state)
    fn = _scan_steps(step_fn, action_shape, t, opts)
    call_keys = list(jax.random.split(jax.random.PRNGKey(1), repeats + 2))
    _, lower_s, compile_s = _time_aot(fn, state, call_keys[0])
    t0 = time.perf_counter()
    state = fn(state, call_keys.pop())
    _block(state)
    first_s = time.perf_counter() - t0
    state = fn(state, call_keys.pop())  # warm-up
    _block(state)
    steps = n * t
    label, desc = RAW_MODES[mode]

    def finish(times: list[float]) -> dict:
        med = _median(times)
        return {
            "env": name,
            "what": label.format(b=getattr(env, "backend", "jax")),
            "part": "raw" if mode == "raw" else "wrapped",
            "mode": mode,
            "description": desc,
            "num_envs": n,
            "steps_per_call": steps,
            "unroll": t,
            "steps_per_s": steps / med,
            "compile_s": lower_s + compile_s,
            "lower_s": lower_s,
            "xla_compile_s": compile_s,
            "first_call_s": first_s,
            "call_s_median": med,
            "call_s_all": times,
            "notes": f"T={t}, {med * 1e3:.1f} ms/call",
        }

    return Job(label, lambda s: fn(s, call_keys.pop()), state, finish)


# ------------------------------------------------------------------------------------------
# (b) Brax PPO


def bench_brax(env, name: str, shape: Shape, repeats: int, episode_length: int):
    from brax.training.agents.ppo import networks as ppo_networks
    from brax.training.agents.ppo import train as ppo

    from demoppo_jax.config import PPOConfig

    act = {"tanh": jnp.tanh, "relu": jax.nn.relu, "swish": jax.nn.swish, "elu": jax.nn.elu}
    pc = PPOConfig()
    per_training_step = shape.steps_per_epoch
    num_evals = repeats + 2  # -> repeats + 1 training epochs (first one compiles)
    num_timesteps = (num_evals - 1) * shape.chunk_epochs * per_training_step
    marks: list[tuple[float, int, dict]] = []

    def progress(step, metrics):
        marks.append((time.perf_counter(), int(step), {k: float(v) for k, v in metrics.items()}))

    factory = functools.partial(
        ppo_networks.make_ppo_networks,
        policy_hidden_layer_sizes=shape.policy_hidden,
        value_hidden_layer_sizes=shape.value_hidden,
        activation=act[shape.activation],
    )
    kwargs = dict(
        num_timesteps=num_timesteps,
        wrap_env=True,
        num_envs=shape.num_envs,
        episode_length=episode_length,
        learning_rate=pc.policy_lr,
        entropy_cost=0.0,
        discounting=pc.gamma,
        gae_lambda=pc.gae_lambda,
        clipping_epsilon=pc.clip_eps,
        max_grad_norm=pc.max_grad_norm,
        unroll_length=shape.brax_unroll,
        batch_size=shape.brax_batch_size,
        num_minibatches=shape.num_minibatches,
        num_updates_per_batch=shape.updates,
        normalize_observations=True,
        reward_scaling=1.0,
        num_evals=num_evals,
        run_evals=False,  # progress_fn after every training epoch; no eval rollouts timed
        seed=0,
    )
    with brax_jax_compat() as shimmed:
        t0 = time.perf_counter()
        ppo.train(environment=env, network_factory=factory, progress_fn=progress, **kwargs)
    total_s = time.perf_counter() - t0
    if not marks:
        raise RuntimeError("Brax's progress_fn was never called")
    first_s = marks[0][0] - t0
    intervals, sps_reported = [], []
    for (ta, sa, _), (tb, sb, mb) in zip(marks, marks[1:], strict=False):
        intervals.append((tb - ta, sb - sa))
        sps_reported.append(mb.get("training/sps", float("nan")))
    steady = [ds / dt for dt, ds in intervals if dt > 0]
    sps = _median(steady)
    epoch_s = _median([dt for dt, _ in intervals])
    compile_s = first_s - epoch_s if intervals else first_s
    return {
        "env": name,
        "what": "brax ppo.train",
        "part": "brax",
        "num_envs": shape.num_envs,
        "steps_per_s": sps,
        "compile_s": compile_s,
        "first_interval_s": first_s,
        "interval_s_median": epoch_s,
        "intervals": [{"seconds": dt, "steps": ds} for dt, ds in intervals],
        "steps_per_s_reported_median": _median(sps_reported),
        "total_s": total_s,
        "num_timesteps": num_timesteps,
        "brax_kwargs": kwargs,
        "device_put_replicated_shim": shimmed,
        "notes": (
            f"first interval {first_s:.1f}s (setup+compile+1 epoch); training/sps "
            f"{_median(sps_reported):,.0f}; {shape.chunk_epochs} train steps/interval"
        ),
    }


# ------------------------------------------------------------------------------------------
# (c)-(e) our trainer


def make_config(name: str, shape: Shape, episode_length: int, seeds: int = 1, ratio: float = 0.0,
                ppo_overrides: dict | None = None, env_overrides: dict | None = None):  # fmt: skip
    from demoppo_jax.config import LfDConfig, PPOConfig, TrainConfig

    fields = dict(
        num_envs=shape.num_envs,
        unroll_length=shape.unroll_length,
        num_minibatches=shape.num_minibatches,
        update_epochs=shape.updates,
        policy_hidden=tuple(shape.policy_hidden),
        value_hidden=tuple(shape.value_hidden),
        activation=shape.activation,
        target_kl=shape.target_kl,
    )
    ppo_cfg = PPOConfig(**{**fields, **(ppo_overrides or {})})
    return TrainConfig(
        env=name,
        env_overrides=tuple(sorted((env_overrides or {}).items())),
        episode_length=episode_length,
        total_steps=ppo_cfg.batch_size * shape.chunk_epochs,
        epochs_per_chunk=shape.chunk_epochs,
        seeds=seeds,
        num_eval_envs=0,
        ppo=ppo_cfg,
        lfd=LfDConfig(ratio=ratio),
    )


def prepare_ours(config, demos=None, label: str = "ours train chunk", part: str = "ours"):
    """Our trainer's chunk: AOT lower/compile, first call, one warm-up. Returns (job, trainer)."""
    from demoppo_jax.train import make_train

    trainer = make_train(config, demos=demos)
    state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    _block(state)
    d = trainer.demos
    _, lower_s, compile_s = _time_aot(trainer.chunk, state, d)
    t0 = time.perf_counter()
    state, metrics = trainer.chunk(state, d)
    _block((state, metrics))
    first_s = time.perf_counter() - t0
    state, metrics = trainer.chunk(state, d)  # warm-up
    _block(state)
    finite = bool(np.all(np.asarray(metrics["health/finite_params"]) > 0))
    c = config
    steps = c.num_runs * c.ppo.num_envs * c.ppo.unroll_length * c.chunk_epochs

    def finish(times: list[float]) -> dict:
        med = _median(times)
        return {
            "env": c.env,
            "what": label,
            "part": part,
            "num_envs": c.ppo.num_envs,
            "runs": c.num_runs,
            "unroll_length": c.ppo.unroll_length,
            "chunk_epochs": c.chunk_epochs,
            "steps_per_chunk": steps,
            "steps_per_s": steps / med,
            "compile_s": lower_s + compile_s,
            "lower_s": lower_s,
            "xla_compile_s": compile_s,
            "first_call_s": first_s,
            "chunk_s_median": med,
            "chunk_s_all": times,
            "epoch_s": med / c.chunk_epochs,
            "wall_per_env_step_us": med / steps * 1e6,
            "finite": finite,
            "config": c.to_dict(),
            "notes": f"{med / c.chunk_epochs * 1e3:.1f} ms/epoch; first call {first_s:.2f}s",
        }

    return Job(label, lambda s: trainer.chunk(s, d)[0], state, finish), trainer


def synthetic_demos(obs_size: int, action_size: int, num_frames: int, seed: int = 0):
    from demoppo_jax.guidance.base import DemoFrames

    k = jax.random.split(jax.random.PRNGKey(seed), 4)
    return DemoFrames(
        obs=jax.random.normal(k[0], (num_frames, obs_size), jnp.float32),
        next_obs=jax.random.normal(k[1], (num_frames, obs_size), jnp.float32),
        action=jax.random.uniform(k[2], (num_frames, action_size), jnp.float32, -1.0, 1.0),
        reward=jax.random.normal(k[3], (num_frames,), jnp.float32),
        terminated=jnp.zeros((num_frames,), jnp.float32),
    )


def load_demos(path: str | None, name: str, obs_size: int, action_size: int, num_frames: int):
    """(DemoFrames, note): the dataset at ``path`` or synthetic frames of the env's sizes."""
    if path:
        try:
            from demoppo_jax import demos as demos_mod
            from demoppo_jax.guidance.base import frames_from_dataset

            ds = demos_mod.load(path, env=name, obs_size=obs_size, action_size=action_size)
            frames = frames_from_dataset(ds)
            return frames, f"demos {path} ({frames.obs.shape[0]} frames)"
        except Exception as e:
            note = f"--demos not usable ({type(e).__name__}: {e}); synthetic used"
            return synthetic_demos(obs_size, action_size, num_frames), note
    return synthetic_demos(obs_size, action_size, num_frames), f"synthetic demos ({num_frames})"


def _time_calls(fn, args: tuple, calls: int) -> tuple[Any, float, float]:
    """AOT-compiles ``fn(*args)``, one warm-up call, then ``calls`` timed calls (inputs kept).

    Returns (output, median seconds, compile seconds).
    """
    compiled, lower_s, compile_s = _time_aot(fn, *args)
    out = compiled(*args)
    _block(out)
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        out = compiled(*args)
        _block(out)
        times.append(time.perf_counter() - t0)
    return out, _median(times), lower_s + compile_s


def bench_kmeans(trainer, state, repeats: int, name: str, num_envs: int):
    """Standalone jitted K-means (obs, actions) and the kmeans method's D_p batch on the
    trainer's sizes."""
    from demoppo_jax.guidance import kmeans as km
    from demoppo_jax.guidance.base import EpochContext

    cfg, pcfg, net = trainer.config.lfd, trainer.config.ppo, trainer.networks
    n = pcfg.batch_size
    m = min(n, cfg.kmeans_max_points)
    k_a = cfg.num_action_clusters or cfg.num_clusters
    ks = jax.random.split(jax.random.PRNGKey(3), 4)
    e_obs = jax.random.normal(ks[0], (n, net.obs_size), jnp.float32)
    e_act = jax.random.uniform(ks[1], (n, net.action_size), jnp.float32, -1.0, 1.0)
    x_obs, x_act = e_obs[:m], e_act[:m]
    rows = []

    def time_fn(fn, *args):
        return _time_calls(fn, args, max(repeats, 10))

    km_rows = {}
    for what, x, k in (("obs", x_obs, cfg.num_clusters), ("act", x_act, k_a)):
        for tol_name, tol in (("cfg", cfg.kmeans_tol), ("full", 0.0)):
            f = jax.jit(lambda key, x, k=k, tol=tol: km.kmeans(key, x, k, cfg.kmeans_iters, tol,
                                                                cfg.kmeans_init))  # fmt: skip
            out, med, comp = time_fn(f, ks[2], x)
            km_rows[(what, tol_name)] = (med, comp, int(out.iterations))
    per_epoch = km_rows[("obs", "cfg")][0] + km_rows[("act", "cfg")][0]
    per_epoch_full = km_rows[("obs", "full")][0] + km_rows[("act", "full")][0]
    rows.append(
        {
            "env": name,
            "what": "kmeans obs+act",
            "part": "lfd",
            "num_envs": num_envs,
            "steps_per_s": None,
            "compile_s": km_rows[("obs", "cfg")][1] + km_rows[("act", "cfg")][1],
            "points": m,
            "dims": [net.obs_size, net.action_size],
            "clusters": [cfg.num_clusters, k_a],
            "kmeans_s_per_epoch": per_epoch,
            "kmeans_s_per_epoch_max_iters": per_epoch_full,
            "obs_s": km_rows[("obs", "cfg")][0],
            "obs_iters": km_rows[("obs", "cfg")][2],
            "act_s": km_rows[("act", "cfg")][0],
            "act_iters": km_rows[("act", "cfg")][2],
            "notes": (
                f"{per_epoch * 1e3:.2f} ms/epoch on {m}x({net.obs_size},{net.action_size}) "
                f"pts, iters {km_rows[('obs', 'cfg')][2]}/{km_rows[('act', 'cfg')][2]}; "
                f"{per_epoch_full * 1e3:.2f} ms at {cfg.kmeans_iters} iters"
            ),
        }
    )
    # full D_p selection (subsample + 2 K-means + demo gather + distances + TD advantages)
    first = lambda x: x[0]  # noqa: E731
    vp = jax.tree.map(first, state.value_params)
    norm = jax.tree.map(first, state.normalizer)

    pp = jax.tree.map(first, state.policy_params)
    method = km.KMeansGuidance(cfg, net, trainer.dp_capacity)

    def dp(key, vp, norm, e_obs, e_act, demos):
        ctx = EpochContext(
            key=key, epoch=jnp.zeros((), jnp.int32), ratio=jnp.asarray(cfg.ratio, jnp.float32),
            e_obs=e_obs, e_action=e_act, e_advantage=jnp.zeros((n,)), e_td=jnp.zeros((n,)),
            policy_params=pp, value_params=vp, normalizer=norm, demos=demos,
            gamma=pcfg.gamma, reward_scaling=pcfg.reward_scaling,
        )  # fmt: skip
        return method.batch(ctx)

    _, med, comp = time_fn(jax.jit(dp), ks[3], vp, norm, e_obs, e_act, trainer.demos)
    rows.append(
        {
            "env": name,
            "what": "kmeans D_p batch",
            "part": "lfd",
            "num_envs": num_envs,
            "steps_per_s": None,
            "compile_s": comp,
            "dp_batch_s": med,
            "batch": n,
            "capacity": trainer.dp_capacity,
            "notes": f"{med * 1e3:.2f} ms/epoch (|E|={n}, D_p capacity {trainer.dp_capacity})",
        }
    )
    return rows


# ------------------------------------------------------------------------------------------
# driver


def bench_stages(trainer, state, repeats: int, name: str, num_envs: int, label: str,
                 calls: int | None = None, whole: bool = True,
                 without_dp: bool = False):  # fmt: skip
    """One epoch of run 0 as a whole and as its stages, each a separately compiled program.

    Stages: rollout (``Trainer.collect``), normaliser + pi_old/V + GAE (``prepare``), K-means and
    D_p (``demo_batch``, LfD only), SGD (``_sgd``). The stages' sum differs from the whole epoch
    by what XLA fuses or schedules across stage boundaries (and the stages' own launches).
    ``calls`` timed calls each (default max(repeats, 5)); ``whole=False``: no whole-epoch row;
    ``without_dp``: also SGD without the D_p batch (LfD only; not in the stages' sum).
    """
    from demoppo_jax.envs import env_jit

    ts = jax.tree.map(lambda x: x[0], state)
    d = trainer.demos
    keys = jax.random.split(jax.random.PRNGKey(7), 3)
    calls = calls or max(repeats, 5)
    jit_env = env_jit(trainer.env)
    epoch_s = epoch_c = None
    if whole:
        _, epoch_s, epoch_c = _time_calls(jit_env(trainer.epoch), (ts, d), calls)
    (_, traj), collect_s, collect_c = _time_calls(jit_env(trainer.collect), (ts, keys[0]), calls)
    (norm, batch, aux), prep_s, prep_c = _time_calls(jax.jit(trainer.prepare), (ts, traj), calls)
    timed = [("rollout (collect)", collect_s, collect_c),
             ("normaliser+GAE (prepare)", prep_s, prep_c)]  # fmt: skip
    dp = None
    if d is not None:
        (dp, _), dp_s, dp_c = _time_calls(
            jax.jit(trainer.demo_batch), (ts, norm, batch, traj, aux, d, keys[1]), calls
        )
        timed.append(("K-means+D_p (demo_batch)", dp_s, dp_c))
    _, sgd_s, sgd_c = _time_calls(jax.jit(trainer._sgd), (ts, norm, batch, dp, keys[2]), calls)
    timed.append(("SGD (_sgd)", sgd_s, sgd_c))
    total = sum(t for _, t, _ in timed)
    if without_dp and dp is not None:
        args = (ts, norm, batch, None, keys[2])
        _, s, c = _time_calls(jax.jit(trainer._sgd), args, calls)
        timed.append(("SGD without D_p", s, c))
    rows = []
    if whole:
        notes = f"{epoch_s * 1e3:.1f} ms (stages sum {total * 1e3:.1f} ms)"
        rows.append({"env": name, "what": f"stages[{label}]: whole epoch", "part": "stages",
                     "num_envs": num_envs, "steps_per_s": None, "compile_s": epoch_c,
                     "stage_s": epoch_s, "stages_sum_s": total, "notes": notes})  # fmt: skip
    for what, t, c in timed:
        share = f", {t / epoch_s:.0%} of the epoch" if whole else ""
        rows.append({"env": name, "what": f"stages[{label}]: {what}", "part": "stages",
                     "num_envs": num_envs, "steps_per_s": None, "compile_s": c, "stage_s": t,
                     "fraction_of_epoch": t / epoch_s if whole else None,
                     "notes": f"{t * 1e3:.1f} ms{share}"})  # fmt: skip
    return rows


def _split_list(values: Sequence[str] | None, cast=str) -> list:
    out = []
    for v in values or ():
        out += [cast(x.strip()) for x in v.split(",") if x.strip()]
    return out


def _env_overrides(p: argparse.ArgumentParser, items: Sequence[str]) -> dict:
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            p.error(f"--env-override {item!r}: expected KEY=VALUE (a key of the env's config)")
        out[key] = yaml.safe_load(value)
    return out


def _ppo_overrides(p: argparse.ArgumentParser, items: Sequence[str]) -> dict:
    import yaml

    from demoppo_jax.config import PPOConfig

    fields = {f.name for f in dataclasses.fields(PPOConfig)}
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or key not in fields:
            p.error(
                f"--ppo {item!r}: expected KEY=VALUE with KEY one of {', '.join(sorted(fields))}"
            )
        v = yaml.safe_load(value)
        out[key] = tuple(v) if isinstance(v, list) else v
    return out


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--env", action="append", help="env name(s), repeatable or comma list (ant)")
    p.add_argument("--preset", default="tiny", choices=["tiny", "paper", "massive", "brax"])
    p.add_argument("--num-envs", action="append", help="override num_envs (comma list: sweep)")
    p.add_argument("--episode-length", type=int, default=None, help="default: the env's")
    p.add_argument("--repeats", type=int, default=5, help="timed calls after warm-up (median)")
    p.add_argument(
        "--parts", default=",".join(DEFAULT_PARTS), help=f"subset of {','.join(ALL_PARTS)}"
    )
    p.add_argument("--skip-brax", action="store_true", help="drop the Brax PPO part")
    p.add_argument("--seeds", type=int, default=5, help="vmapped seeds for part (e); <2 = off")
    p.add_argument("--lfd-ratio", type=float, default=0.2, help="lfd.ratio for part (d); 0 = off")
    p.add_argument("--demos", default=None, help="demo dataset (.npz); default: synthetic frames")
    p.add_argument("--demo-frames", type=int, default=20_000, help="synthetic demo frames")
    p.add_argument("--json", default=None, help="write all numbers here")
    p.add_argument("--ppo", action="append", default=[], metavar="KEY=VALUE",
                   help="PPOConfig field for our trainer, e.g. --ppo network_precision=highest "
                        "(repeatable; YAML values)")  # fmt: skip
    p.add_argument("--env-override", action="append", default=[], metavar="KEY=VALUE",
                   help="env config key for every part, e.g. --env-override ls_iterations=4 "
                        "(repeatable; YAML values; keys: envs.default_config(name))")  # fmt: skip
    p.add_argument("--matmul-precision", default=None, choices=["default", "high", "highest"],
                   help="jax_default_matmul_precision for everything (the CLI runs 'highest'); "
                        "default: JAX's own")  # fmt: skip
    args = p.parse_args(argv)
    args.env = _split_list(args.env) or ["ant"]
    args.num_envs = _split_list(args.num_envs, int) or [None]
    args.ppo = _ppo_overrides(p, args.ppo)
    args.env_override = _env_overrides(p, args.env_override)
    args.parts = _split_list([args.parts])
    bad = sorted(set(args.parts) - set(ALL_PARTS))
    if bad:
        p.error(f"unknown --parts {bad}; valid: {', '.join(ALL_PARTS)}")
    if args.skip_brax:
        args.parts = [x for x in args.parts if x != "brax"]
    if args.repeats < 1:
        p.error("--repeats must be >= 1")
    return args


def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0]}
    for pkg in ("jax", "jaxlib", "brax", "mujoco", "mujoco-mjx", "flax", "optax"):
        try:
            out[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _fmt_sps(x) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:,.0f}"


def write_json(path: str | Path, result: dict) -> None:
    """Writes a benchmark result as indented JSON, creating parent directories."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2, default=float) + "\n")


def append_json(path: str | Path, rows: list) -> None:
    """Appends ``rows`` to the JSON list in ``path`` (created when absent)."""
    path = Path(path)
    before = json.loads(path.read_text()) if path.exists() else []
    path.write_text(json.dumps(before + rows, indent=1))


def render_table(head, body, left) -> str:
    """Aligned text table; ``left(i)`` says whether column ``i`` is left-aligned."""
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h)
              for i, h in enumerate(head)]  # fmt: skip

    def line(cells):
        return "  ".join(
            c.ljust(w) if left(i) else c.rjust(w)
            for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        ).rstrip()

    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(head), sep] + [line(b) for b in body])


def format_table(rows: list[dict]) -> str:
    head = ("env", "what", "num_envs", "steps/s", "compile s", "notes")
    body = []
    for r in rows:
        comp = r.get("compile_s")
        body.append(
            (
                str(r.get("env", "")),
                str(r.get("what", "")),
                str(r.get("num_envs", "") or ""),
                _fmt_sps(r.get("steps_per_s")),
                "-" if comp is None else f"{comp:.1f}",
                str(r.get("notes", "")),
            )
        )
    return render_table(head, body, left=lambda i: i not in (2, 3, 4))


def _run_part(rows: list[dict], fn, env_name, what, num_envs, *a, **kw):
    """Runs one part; a failure becomes a row with 'error' (the benchmark goes on)."""
    print(f"[bench] {env_name} n={num_envs}: {what} ...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    try:
        out = fn(*a, **kw)
    except Exception as e:
        traceback.print_exc()
        first_line = str(e).splitlines()[0] if str(e) else ""
        rows.append(
            {
                "env": env_name,
                "what": what,
                "num_envs": num_envs,
                "steps_per_s": None,
                "compile_s": None,
                "error": f"{type(e).__name__}: {e}",
                "notes": f"ERROR {type(e).__name__}: {first_line[:80]}",
            }
        )
        return None
    print(f"[bench]   done in {time.perf_counter() - t0:.1f}s", file=sys.stderr, flush=True)
    return out


def bench_env(name: str, num_envs: int | None, args, save=None) -> list[dict]:
    """Rows of one (env, num_envs) workload; ``save(rows)`` is called before the Brax part."""
    rows: list[dict] = []
    env, note = resolve_env(name, args.env_override)
    if env is None:
        return [{"env": name, "what": "-", "num_envs": num_envs, "steps_per_s": None,
                 "compile_s": None, "skipped": True, "notes": note}]  # fmt: skip
    shape = preset_shape(args.preset, name)
    try:
        if num_envs is not None:
            shape = shape.with_num_envs(num_envs)
        shape.check()
    except ValueError as e:
        return [{"env": name, "what": "-", "num_envs": num_envs, "steps_per_s": None,
                 "compile_s": None, "error": str(e), "notes": f"ERROR {e}"}]  # fmt: skip
    ep_len = int(args.episode_length or env.episode_length)
    n = shape.num_envs
    parts = set(args.parts)
    shape_info = {**dataclasses.asdict(shape), "unroll_length_ours": shape.unroll_length,
                  "steps_per_epoch": shape.steps_per_epoch, "episode_length": ep_len}  # fmt: skip

    # 1. COMPILE AND WARM UP EVERY INTERLEAVED JOB
    jobs: dict[str, Job] = {}
    modes = (["raw"] if "raw" in parts else []) + (
        ["wrapped", "wrapped_vmap"] if "wrapped" in parts else []
    )
    for mode in modes:
        job = _run_part(rows, prepare_raw, name, mode, n, env, name, shape, args.repeats, mode,
                        ep_len)  # fmt: skip
        if job:
            jobs[mode] = job
    want_lfd = "lfd" in parts and args.lfd_ratio > 0
    want_seeds = "seeds" in parts and args.seeds > 1
    lfd_trainer, ours_trainer, dnote = None, None, ""
    config_of = functools.partial(make_config, name, shape, ep_len, ppo_overrides=args.ppo,
                                  env_overrides=args.env_override)  # fmt: skip
    if "ours" in parts or want_lfd or want_seeds or "stages" in parts:
        cfg = config_of()
        out = _run_part(rows, prepare_ours, name, "ours train chunk", n, cfg)
        if out:
            jobs["ours"], ours_trainer = out
    if want_lfd:
        demos, dnote = load_demos(args.demos, name, env.observation_size, env.action_size,
                                  args.demo_frames)  # fmt: skip
        cfg = config_of(ratio=args.lfd_ratio)
        label = f"ours +LfD r={args.lfd_ratio:g}"
        out = _run_part(rows, prepare_ours, name, label, n, cfg, demos, label, "lfd")
        if out:
            jobs["lfd"], lfd_trainer = out
    if want_seeds:
        cfg = config_of(seeds=args.seeds)
        label = f"ours seeds={args.seeds}"
        out = _run_part(rows, prepare_ours, name, label, n, cfg, None, label, "seeds")
        if out:
            jobs["seeds"] = out[0]

    # 2. TIME THEM ROUND-ROBIN
    if jobs:
        print(f"[bench] {name} n={n}: timing {', '.join(jobs)} interleaved x{args.repeats}",
              file=sys.stderr, flush=True)  # fmt: skip
        run_interleaved(list(jobs.values()), args.repeats)
    res: dict[str, dict] = {}
    for key, job in jobs.items():
        if job.error:
            rows.append({"env": name, "what": job.label, "num_envs": n, "steps_per_s": None,
                         "compile_s": None, "error": job.error,
                         "notes": f"ERROR {job.error.splitlines()[0][:80]}"})  # fmt: skip
        else:
            res[key] = job.finish(job.times)
            rows.append(res[key])

    # 3. COMPARISONS
    base, raw = res.get("ours"), res.get("raw")
    for mode in ("wrapped", "wrapped_vmap"):
        if raw and mode in res:
            frac = res[mode]["steps_per_s"] / raw["steps_per_s"]
            res[mode]["fraction_of_raw"] = frac
            res[mode]["notes"] += f"; {frac:.0%} of raw"
    if base:
        base["notes"] += f"; T={base['unroll_length']}, {base['chunk_epochs']} epochs/chunk"
    if "lfd" in res:
        row = res["lfd"]
        row["demos"] = dnote
        if base:
            row["epoch_s_lfd_off"] = base["epoch_s"]
            row["lfd_overhead"] = row["epoch_s"] / base["epoch_s"] - 1.0
            row["notes"] = (
                f"epoch {row['epoch_s'] * 1e3:.1f} ms vs {base['epoch_s'] * 1e3:.1f} ms off "
                f"({row['lfd_overhead']:+.0%}); {dnote}"
            )
    if "seeds" in res and base:
        row = res["seeds"]
        ratio = row["chunk_s_median"] / base["chunk_s_median"]
        row["cost_vs_one_seed"] = ratio
        verdict = ""
        if args.seeds == 5:
            row["target_cost"] = 2.0
            row["target_met"] = ratio <= 2.0
            verdict = " (target <= 2x: " + ("PASS" if ratio <= 2.0 else "FAIL") + ")"
        row["notes"] = (
            f"{args.seeds} seeds cost {ratio:.2f}x one seed{verdict}; "
            f"{row['wall_per_env_step_us']:.3f} vs {base['wall_per_env_step_us']:.3f} us/env-step"
        )

    # 4. K-MEANS AND D_p SELECTION, STANDALONE
    if lfd_trainer is not None and "lfd" in res:
        km_rows = _run_part(rows, bench_kmeans, name, "kmeans", n, lfd_trainer,
                            jobs["lfd"].carry, args.repeats, name, n)  # fmt: skip
        for kr in km_rows or ():
            t = kr.get("kmeans_s_per_epoch", kr.get("dp_batch_s"))
            kr["fraction_of_lfd_epoch"] = t / res["lfd"]["epoch_s"]
            kr["notes"] += f"; {kr['fraction_of_lfd_epoch']:.0%} of an LfD epoch"
            rows.append(kr)

    # 4b. STAGES OF ONE EPOCH, EACH COMPILED ALONE
    if "stages" in parts:
        for label, trainer, key in (("off", ours_trainer, "ours"), ("lfd", lfd_trainer, "lfd")):
            if trainer is not None and key in jobs:
                rows += _run_part(rows, bench_stages, name, f"stages {label}", n, trainer,
                                  jobs[key].carry, args.repeats, name, n, label) or []  # fmt: skip
    del jobs, lfd_trainer, ours_trainer

    # 5. BRAX (runs its own loop; after our jobs are freed)
    if "brax" in parts:
        if save is not None:
            save(rows)
        r = _run_part(rows, bench_brax, name, "brax ppo.train", n, env, name, shape,
                      args.repeats, ep_len)  # fmt: skip
        if r:
            rows.append(r)
            if base:
                r["vs_ours"] = r["steps_per_s"] / base["steps_per_s"]
                r["notes"] += f"; ours/brax {base['steps_per_s'] / r['steps_per_s']:.2f}x"

    if raw:
        for r in rows:
            if r.get("part") in ("brax", "ours", "lfd", "seeds") and r.get("steps_per_s"):
                r["fraction_of_raw"] = r["steps_per_s"] / raw["steps_per_s"]
    order = {"raw": 0, "wrapped": 1, "brax": 2, "ours": 3, "lfd": 4, "seeds": 5, "stages": 6}
    rows.sort(key=lambda r: order.get(r.get("part", ""), 9))  # stable: errors last
    for r in rows:
        r.setdefault("preset", args.preset)
        r.setdefault("shape", shape_info)
    return rows


def main(argv: Sequence[str] | None = None) -> dict:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    warnings.filterwarnings("ignore", message=".*[Dd]onat.*")
    warnings.filterwarnings("ignore", message=".*Brax System.*")
    if args.matmul_precision:  # before anything is traced; the MLPs keep ppo.network_precision
        jax.config.update("jax_default_matmul_precision", args.matmul_precision)
    dev = jax.devices()[0]
    rows: list[dict] = []
    t_all = time.perf_counter()

    def save(new_rows: list[dict]) -> None:  # so a run cut short keeps what it measured
        if args.json:
            write_json(args.json, _result(argv, args, dev, rows + new_rows, t_all))
            print(format_table(rows + new_rows), file=sys.stderr, flush=True)

    for name in args.env:
        for n in args.num_envs:
            rows += bench_env(name, n, args, save)
            save([])
    result = _result(argv, args, dev, rows, t_all)
    if args.json:
        write_json(args.json, result)
    print(
        f"\ndevice: {dev.device_kind} ({dev.platform}); jax {result['versions']['jax']}, "
        f"brax {result['versions']['brax']}, mujoco {result['versions']['mujoco']}, "
        f"mjx {result['versions']['mujoco-mjx']}; preset {args.preset}; "
        f"matmul precision {result['matmul_precision']}; total {result['total_s']:.0f}s"
    )
    print(format_table(rows))
    return result


def _result(argv, args, dev, rows, t_all) -> dict:
    return {
        "command": shlex.join([sys.executable, str(Path(__file__))] + argv),
        "argv": argv,
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "device": dev.device_kind,
        "platform": dev.platform,
        "num_devices": jax.device_count(),
        "versions": _versions(),
        "preset": args.preset,
        "matmul_precision": args.matmul_precision or "jax default",
        "xla_flags": os.environ.get("XLA_FLAGS", ""),  # e.g. command-buffer experiments
        "options": {k: v for k, v in vars(args).items()},
        "total_s": time.perf_counter() - t_all,
        "results": rows,
    }


if __name__ == "__main__":
    main()

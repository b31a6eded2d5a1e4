"""Data-parallel scaling of our trainer in one process: 1 device vs n devices.

For each ``--env`` and LfD off/on (ratio ``--lfd-ratio``, synthetic demos of the env's sizes),
the brax preset of ``bench/throughput.py`` (``--tiny``: its tiny preset) is trained on each
device count n of ``--devices`` (default: 1 and all visible) with the *total* env count scaled
with n (``num_envs = base_envs * n``: weak scaling, the same work per device). Per row:
AOT compile seconds, median steady-state chunk seconds (``--repeats`` calls after a warm-up,
all device counts timed round-robin), env-steps/s and the scaling efficiency
``steps/s(n) / (n * steps/s(1))``.

Learning-curve check (numerical equivalence of the sharded program): for the same seed and the
SAME total env count (``base_envs``, i.e. ``base_envs / n`` per device), ``--curve-chunks``
chunks on n devices vs 1 device. Reported: the max relative difference of every finite
``train/*`` metric over the first K epochs (``--curve-k``, default one chunk) and of
``train/episode_return`` over all curve epochs, the mean return of the last chunk on both, and a
Welch t-test on the last chunk's per-epoch returns. The 1-device curve reuses the n=1 timing
trainer's compiled chunk (same config); eval is not run (``num_eval_envs = 0``).

    python bench/scaling.py --tiny --env probe_reach --devices 1,2          # CPU (forced devices)
    python bench/scaling.py --env ant,humanoid --json bench/scaling.json    # GPU host
    python bench/scaling.py --env ant --devices 1,2,4,8 --skip-lfd --repeats 10
"""

from __future__ import annotations

import os

os.environ.setdefault("NCCL_NVLS_ENABLE", "0")  # the GPU hosts require NVLink multicast off

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import datetime  # noqa: E402
import math  # noqa: E402
import shlex  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from pathlib import Path  # noqa: E402

import jax  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import throughput as tp  # noqa: E402

DEFAULT_ENVS = ("ant", "humanoid")
METRIC = "train/episode_return"


# ------------------------------------------------------------------------------------------
# configs


def base_shape(name: str, tiny: bool) -> tp.Shape:
    return tp.preset_shape("tiny" if tiny else "brax", name)


def scaled_config(name, shape: tp.Shape, ep_len, num_envs, unroll, devices, ratio, epochs):
    """throughput.make_config's config with num_envs / unroll / devices / chunk length set."""
    cfg = tp.make_config(name, shape, ep_len, ratio=ratio)
    ppo = dataclasses.replace(cfg.ppo, num_envs=num_envs, unroll_length=unroll)
    return dataclasses.replace(
        cfg,
        ppo=ppo,
        num_devices=devices,
        epochs_per_chunk=epochs,
        total_steps=num_envs * unroll * epochs,
    )


# ------------------------------------------------------------------------------------------
# learning-curve comparison


# metrics whose value is a cancelling sum of terms of size ~1 (normalised advantages): their
# difference is measured against that size, not against the ~1e-3 they cancel to
UNIT_SCALE = ("train/policy_loss",)


def _rel(x, y, scale: float | None = None) -> float:
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.any():
        return 0.0
    denom = np.abs(x[ok]) + 1e-6 if scale is None else scale
    return float(np.max(np.abs(x[ok] - y[ok]) / denom))


def run_curve(trainer, chunks: int) -> dict[str, np.ndarray]:
    """Fresh state (the config's seed), ``chunks`` chunks; metrics of run 0 stacked [epochs]."""
    state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    out: dict[str, list] = {}
    for _ in range(chunks):
        state, m = trainer.chunk(state, trainer.demos)
        for k, v in jax.device_get(m).items():
            out.setdefault(k, []).append(np.asarray(v)[0])
    del state
    return {k: np.concatenate(v) for k, v in out.items()}


def compare_curves(ref: dict, other: dict, k: int, last: int, tol: float) -> dict:
    from scipy import stats

    keys = [key for key in ref if key.startswith("train/") and np.isfinite(ref[key][:k]).any()]
    per_key = {
        key: _rel(ref[key][:k], other[key][:k], 1.0 if key in UNIT_SCALE else None) for key in keys
    }
    worst = max(per_key, key=per_key.get) if per_key else None
    a, b = ref[METRIC][-last:], other[METRIC][-last:]
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    mean_a = float(np.mean(a)) if a.size else float("nan")
    mean_b = float(np.mean(b)) if b.size else float("nan")
    if a.size >= 2 and b.size >= 2 and (np.std(a) > 0 or np.std(b) > 0):
        t, p = stats.ttest_ind(a, b, equal_var=False)
        t, p = float(t), float(p)
    elif a.size and b.size and np.array_equal(a, b):
        t, p = 0.0, 1.0
    else:
        t, p = float("nan"), float("nan")
    mean_rel = abs(mean_b - mean_a) / (abs(mean_a) + 1e-6)
    return {
        "first_k_epochs": k,
        "max_rel_diff": per_key[worst] if worst else 0.0,
        "max_rel_diff_metric": worst,
        "max_rel_diff_per_metric": per_key,
        "return_max_rel_diff_all_epochs": _rel(ref[METRIC], other[METRIC]),
        "last_epochs": last,
        "return_mean_1dev": mean_a,
        "return_mean_ndev": mean_b,
        "return_mean_rel_diff": mean_rel,
        "welch_t": t,
        "welch_p": p,
        "mean_tolerance": tol,
        "equivalent": bool(mean_rel <= tol or (math.isfinite(p) and p > 0.05)),
        "returns_1dev": ref[METRIC].tolist(),
        "returns_ndev": other[METRIC].tolist(),
    }


# ------------------------------------------------------------------------------------------
# one (env, lfd) group


def _error_row(name, lfd_label, n, num_envs, err) -> dict:
    return {"env": name, "lfd": lfd_label, "devices": n, "num_envs": num_envs,
            "steps_per_s": None, "compile_s": None, "error": err,
            "notes": f"ERROR {err.splitlines()[0][:90]}"}  # fmt: skip


def bench_group(name, env, ratio, args) -> list[dict]:
    shape = base_shape(name, args.tiny)
    base = args.base_envs or shape.num_envs
    unroll = args.unroll or shape.unroll_length
    epochs = args.epochs_per_chunk or shape.chunk_epochs
    ep_len = int(args.episode_length or env.episode_length)
    lfd_label = f"r={ratio:g}" if ratio > 0 else "off"
    demos, dnote = (None, "")
    if ratio > 0:
        frames = args.demo_frames or (2_000 if args.tiny else 20_000)
        demos, dnote = tp.load_demos(None, name, env.observation_size, env.action_size, frames)
    visible = jax.device_count()
    rows: list[dict] = []
    jobs: dict[int, tp.Job] = {}
    trainers: dict[int, object] = {}
    configs = {}
    for n in args.devices:
        if n > visible:
            rows.append(_error_row(name, lfd_label, n, base * n, f"only {visible} device(s)"))
            continue
        cfg = scaled_config(name, shape, ep_len, base * n, unroll, n, ratio, epochs)
        label = f"{name} lfd={lfd_label} n={n}"
        print(f"[scaling] {label}: compile + warm-up ({base * n} envs)", file=sys.stderr,
              flush=True)  # fmt: skip
        try:
            cfg.validate()
            jobs[n], trainers[n] = tp.prepare_ours(cfg, demos, label, "scaling")
            configs[n] = cfg
        except Exception as e:
            traceback.print_exc()
            rows.append(_error_row(name, lfd_label, n, base * n, f"{type(e).__name__}: {e}"))
    if jobs:
        print(f"[scaling] {name} lfd={lfd_label}: timing n={list(jobs)} x{args.repeats}",
              file=sys.stderr, flush=True)  # fmt: skip
        tp.run_interleaved(list(jobs.values()), args.repeats)
    res: dict[int, dict] = {}
    for n, job in jobs.items():
        if job.error:
            rows.append(_error_row(name, lfd_label, n, base * n, job.error))
            continue
        r = job.finish(job.times)
        r.update(devices=n, lfd=lfd_label, lfd_ratio=ratio, envs_per_device=base, demos=dnote)
        r.pop("what", None)
        res[n] = r
    ref = res.get(1)
    for n, r in res.items():
        r["efficiency"] = r["steps_per_s"] / (n * ref["steps_per_s"]) if ref else None
        r["notes"] = f"{r['epoch_s'] * 1e3:.1f} ms/epoch, T={r['unroll_length']}, E={epochs}"
    # free the timing states (the trainers' compiled chunks stay cached)
    for job in jobs.values():
        job.carry = None

    # LEARNING CURVES: same total env count (base), n devices vs 1
    if args.curve_chunks > 0 and 1 in trainers and len(res) > 1:
        k = args.curve_k or epochs
        last = epochs
        try:
            print(f"[scaling] {name} lfd={lfd_label}: curve n=1 ({base} envs)", file=sys.stderr,
                  flush=True)  # fmt: skip
            ref_curve = run_curve(trainers[1], args.curve_chunks)
        except Exception as e:
            traceback.print_exc()
            ref_curve = None
            for r in res.values():
                r["curve_error"] = f"{type(e).__name__}: {e}"
        for n, r in res.items():
            if n == 1 or ref_curve is None:
                continue
            if base % n:
                r["curve_error"] = f"base_envs {base} not divisible by {n}"
                continue
            try:
                print(f"[scaling] {name} lfd={lfd_label}: curve n={n} ({base} envs)",
                      file=sys.stderr, flush=True)  # fmt: skip
                cfg = scaled_config(name, shape, ep_len, base, unroll, n, ratio, epochs)
                from demoppo_jax.train import make_train

                other = run_curve(make_train(cfg, demos=demos), args.curve_chunks)
                r["curve"] = compare_curves(ref_curve, other, k, last, args.curve_tol)
            except Exception as e:
                traceback.print_exc()
                r["curve_error"] = f"{type(e).__name__}: {e}"
        if ref_curve is not None:
            res[1]["curve_reference"] = {METRIC: ref_curve[METRIC].tolist()}
    del trainers, jobs
    return [res[n] for n in sorted(res)] + rows


# ------------------------------------------------------------------------------------------
# driver


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--env", action="append", help="env name(s), comma list (ant,humanoid)")
    p.add_argument("--devices", default=None, help="device counts, comma list (1,all visible)")
    p.add_argument("--base-envs", type=int, default=None,
                   help="envs per device (brax: ant 4096, humanoid 2048; tiny 16)")  # fmt: skip
    p.add_argument("--unroll", type=int, default=None, help="our unroll_length (preset's)")
    p.add_argument("--epochs-per-chunk", type=int, default=None, help="epochs per timed chunk")
    p.add_argument("--repeats", type=int, default=5, help="timed chunks per config (median)")
    p.add_argument("--episode-length", type=int, default=None, help="default: the env's")
    p.add_argument("--tiny", action="store_true", help="tiny preset (CPU smoke sizes)")
    p.add_argument("--skip-lfd", action="store_true", help="LfD off only")
    p.add_argument("--lfd-ratio", type=float, default=0.2)
    p.add_argument("--demo-frames", type=int, default=None, help="synthetic demo frames")
    p.add_argument("--curve-chunks", type=int, default=2, help="chunks per curve run; 0 = off")
    p.add_argument("--curve-k", type=int, default=None, help="epochs compared (one chunk)")
    p.add_argument("--curve-tol", type=float, default=0.05, help="last-chunk mean return tol")
    p.add_argument("--json", default=None, help="write all numbers here")
    args = p.parse_args(argv)
    args.env = tp._split_list(args.env) or list(DEFAULT_ENVS)
    if args.devices:
        devs = tp._split_list([args.devices], int)
    else:
        devs = [1, jax.device_count()]
    args.devices = sorted(set([1] + devs))  # n=1 is the efficiency / curve reference
    if args.repeats < 1 or min(args.devices) < 1:
        p.error("--repeats and --devices must be >= 1")
    return args


def _fmt(x, spec: str) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, spec)


def format_table(rows: list[dict]) -> str:
    head = ("env", "lfd", "dev", "num_envs", "compile s", "chunk s", "steps/s", "eff",
            "curve rel", "ret 1dev", "ret ndev", "welch p", "notes")  # fmt: skip
    body = []
    for r in rows:
        c = r.get("curve") or {}
        notes = r.get("notes", "")
        if r.get("curve_error"):
            notes += f"; curve ERROR {r['curve_error'][:60]}"
        body.append(
            (
                str(r.get("env", "")),
                str(r.get("lfd", "")),
                str(r.get("devices", "")),
                str(r.get("num_envs", "")),
                _fmt(r.get("compile_s"), ".1f"),
                _fmt(r.get("chunk_s_median"), ".3f"),
                _fmt(r.get("steps_per_s"), ",.0f"),
                _fmt(r.get("efficiency"), ".2f"),
                _fmt(c.get("max_rel_diff"), ".1e"),
                _fmt(c.get("return_mean_1dev"), ".3g"),
                _fmt(c.get("return_mean_ndev"), ".3g"),
                _fmt(c.get("welch_p"), ".2f"),
                notes,
            )
        )
    left = {0, 1, len(head) - 1}
    return tp.render_table(head, body, left=lambda i: i in left)


def main(argv: Sequence[str] | None = None) -> dict:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    warnings.filterwarnings("ignore", message=".*[Dd]onat.*")
    dev = jax.devices()[0]
    rows: list[dict] = []
    t_all = time.perf_counter()
    ratios = [0.0] + ([] if args.skip_lfd or args.lfd_ratio <= 0 else [args.lfd_ratio])
    for name in args.env:
        env, note = tp.resolve_env(name)
        if env is None:
            rows.append({"env": name, "lfd": "-", "devices": "-", "skipped": True, "notes": note})
            continue
        for ratio in ratios:
            rows += bench_group(name, env, ratio, args)
    result = {
        "command": shlex.join([sys.executable, str(Path(__file__))] + argv),
        "argv": argv,
        "env_vars": {k: os.environ.get(k) for k in
                     ("XLA_FLAGS", "JAX_PLATFORMS", "NCCL_NVLS_ENABLE", "CUDA_VISIBLE_DEVICES")},
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "device": dev.device_kind,
        "platform": dev.platform,
        "num_devices": jax.device_count(),
        "versions": tp._versions(),
        "options": dict(vars(args)),
        "total_s": time.perf_counter() - t_all,
        "results": rows,
    }  # fmt: skip
    if args.json:
        tp.write_json(args.json, result)
    print(
        f"\ndevice: {jax.device_count()} x {dev.device_kind} ({dev.platform}); "
        f"jax {result['versions']['jax']}, mjx {result['versions']['mujoco-mjx']}; "
        f"{'tiny' if args.tiny else 'brax'} preset; total {result['total_s']:.0f}s"
    )
    print(format_table(rows))
    return result


if __name__ == "__main__":
    main()

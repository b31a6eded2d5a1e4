"""Train PPO / DemoPPO: ``python -m experiments.run env=ant lfd.ratio=0.2``.

Everything is validated before anything compiles or is written; results go to the run
directory (printed at start and end): config.yaml, metrics.csv, tb/, checkpoints/,
learning_curve.png, summary.json.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import sys
import time
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from demoppo_jax.config import flatten
from experiments import schema
from experiments.common import (
    UserError,
    fail,
    load_demo_frames,
    protect_stdout,
    run_compose_app,
    set_precision,
    use_compilation_cache,
)

schema.register()

# Keys a resumed run may change: they do not alter the training computation.
RESUME_MUTABLE = ("total_steps", "logging.", "resume", "overwrite", "num_eval_envs", "time_limit_s",
                  "compilation_cache_dir")  # fmt: skip
# of those, the top-level settings this command's value replaces the saved one for
RESUME_TAKEN = tuple(
    k for k in RESUME_MUTABLE if not k.endswith(".") and k not in ("resume", "overwrite")
)
RUN_MARKERS = ("config.yaml", "metrics.csv", "checkpoints")
MIN_FREE_BYTES = 200 * 2**20


def _touched(overrides: list[str]) -> list[str]:
    """Config paths the user's command-line overrides touch (groups map to their package)."""
    group_pkg = {"env": "env.", "preset": "ppo.", "lfd": "lfd.", "logging": "logging."}
    out = []
    for o in overrides:
        key = o.split("=", 1)[0].lstrip("+~")
        out.append(group_pkg.get(key, key))
    return out


def resolve_resume(cfg: DictConfig, overrides: list[str]) -> DictConfig:
    """The saved run config, with only the run-neutral overrides of this command applied."""
    run_dir = Path(cfg.resume)
    saved_path = run_dir / "config.yaml"
    if not saved_path.exists():
        raise UserError(f"resume={run_dir}: no run there ({saved_path} is missing)")
    try:
        saved = OmegaConf.merge(OmegaConf.structured(schema.RunSchema), OmegaConf.load(saved_path))
        missing = sorted(OmegaConf.missing_keys(saved))
    except Exception as e:  # noqa: BLE001 - YAML syntax, wrong types, unknown keys
        raise UserError(f"resume={run_dir}: {saved_path} is not a valid run config ({e})") from None
    if missing:
        raise UserError(f"resume={run_dir}: {saved_path} lacks required key(s) {missing}")
    a = flatten(OmegaConf.to_container(saved, resolve=True))
    b = flatten(OmegaConf.to_container(cfg, resolve=True))
    touched = [t for t in _touched(overrides) if not t.startswith("resume")]
    bad = [
        f"{k}: saved={a.get(k)!r} requested={b.get(k)!r}"
        for k in sorted(set(a) | set(b))
        if any(k == t or (t.endswith(".") and k.startswith(t)) for t in touched)
        and not k.startswith(RESUME_MUTABLE)
        and a.get(k) != b.get(k)
    ]
    if bad:
        raise UserError(
            f"resume={run_dir}: the run was trained with a different config; mismatching keys: "
            + "; ".join(bad)
        )
    for k in RESUME_TAKEN:
        if k in touched:
            saved[k] = cfg[k]
    for k in b:
        if k.startswith("logging.") and any(
            k == t or k.startswith(t) for t in touched if t.startswith("logging")
        ):
            OmegaConf.update(saved, k, OmegaConf.select(cfg, k))
    saved.resume = str(run_dir)
    return saved


def prepare_run_dir(cfg: DictConfig) -> Path:
    """The run directory, checked (not created): free of another run, writable, enough disk."""
    if cfg.resume:
        run_dir = Path(cfg.resume)
    else:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        run_dir = Path(cfg.logging.run_dir or f"runs/{cfg.env.name}/{stamp}")
        if run_dir.exists() and any((run_dir / m).exists() for m in RUN_MARKERS):
            if not cfg.overwrite:
                raise UserError(
                    f"{run_dir} already holds a run; pass resume={run_dir} to continue it, "
                    "overwrite=true to replace it, or choose another logging.run_dir"
                )
    probe = run_dir
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise UserError(f"cannot create the run directory {run_dir}: {probe} is not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise UserError(f"cannot write the run directory {run_dir}: {probe} is not writable")
    free = shutil.disk_usage(probe).free
    if free < MIN_FREE_BYTES:
        raise UserError(
            f"only {free >> 20} MiB free on the disk of {run_dir} (at least {MIN_FREE_BYTES >> 20} "
            "MiB needed for checkpoints and logs)"
        )
    return run_dir


def _warn(msg: str) -> None:
    print(f"warning: {msg}", file=sys.stderr, flush=True)


def _hydra_overrides() -> list[str]:
    try:
        return list(HydraConfig.get().overrides.task)
    except ValueError:
        return []


def _already_finished(run_dir: Path, epoch: int, config) -> dict:
    """Resuming a finished run changes nothing: its summary.json and files stay as they are."""
    steps = epoch * config.steps_per_epoch
    print(
        f"resume={run_dir}: the run already finished ({epoch} epochs, {steps:,} env steps per "
        f"run); nothing changed. To train it further pass total_steps=N with N > {steps}"
    )
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        summary = {"run_dir": str(run_dir.absolute()), "epochs": epoch}
    summary["exit_code"] = 0
    summary["already_finished"] = True
    return summary


def train(cfg: DictConfig, overrides: list[str] | None = None) -> dict:
    """Runs the whole job described by a composed config. Returns the summary dict."""
    overrides = _hydra_overrides() if overrides is None else overrides
    # VALIDATE EVERYTHING BEFORE ANY COMPILE OR WRITE
    if cfg.resume:
        cfg = resolve_resume(cfg, overrides)
    set_precision(cfg.matmul_precision)
    cache = use_compilation_cache(cfg.get("compilation_cache_dir"))
    cache_start = dict(cache) if cache else None
    limit = cfg.get("time_limit_s")
    if limit is not None and not limit > 0:
        raise UserError(f"time_limit_s must be > 0 seconds (or null for none), got {limit!r}")
    import envs
    from demoppo_jax import checkpoint as ckpt
    from demoppo_jax.config import ConfigError
    from demoppo_jax.loop import NonFiniteError, run_chunks
    from demoppo_jax.train import make_env, make_train

    try:
        config = schema.to_train_config(cfg)
        config.validate()
        if config.env not in envs.names():
            raise UserError(f"unknown env {config.env!r}; valid names: {', '.join(envs.names())}")
        env = make_env(config)
    except (ConfigError, ValueError, TypeError) as e:
        raise UserError(str(e)) from None
    if cfg.resume:  # the checkpoint must belong to this exact training computation
        if not ckpt.checkpoint_steps(cfg.resume):
            where = Path(cfg.resume) / "checkpoints"
            raise UserError(
                f"resume={cfg.resume}: no checkpoint in {where} (the run stopped before its first "
                f"one); start it again with logging.run_dir={cfg.resume} overwrite=true"
            )
        try:
            saved_cfg = ckpt.read_config(cfg.resume)
        except ckpt.CheckpointError as e:
            raise UserError(f"resume={cfg.resume}: {e}") from None
        mism = ckpt.config_mismatch(saved_cfg, config)
        if mism:
            raise UserError(
                f"checkpoint in {cfg.resume} belongs to another config; "
                "mismatching keys: " + "; ".join(mism)
            )
    run_dir = prepare_run_dir(cfg)
    demo_info: dict = {}  # records demos/<env>/expert.npz once if the env ships an expert:
    demos = load_demo_frames(config, env, demo_info)
    try:
        trainer = make_train(config, demos=demos, env=env)
    except ValueError as e:
        raise UserError(str(e)) from None

    import jax

    warm = None
    if cfg.get("init_from") and not cfg.resume:  # a resumed run restores its own networks
        abstract = jax.eval_shape(trainer.init_runs, trainer.run_keys(), trainer.run_ratios())
        try:
            warm, warm_info = ckpt.load_warm_start(cfg.init_from, abstract)
        except ckpt.CheckpointError as e:
            raise UserError(f"init_from={cfg.init_from}: {e}") from None

    start_chunk, resume_epoch, step, skipped = 0, None, None, []
    if cfg.resume:
        abstract = jax.eval_shape(trainer.init_runs, trainer.run_keys(), trainer.run_ratios())
        if trainer.mesh is not None:
            shard = trainer.state_shardings(abstract)
            abstract = jax.tree.map(
                lambda a, s: jax.ShapeDtypeStruct(a.shape, a.dtype, sharding=s), abstract, shard
            )
        try:
            state, progress, step = ckpt.restore(run_dir, abstract, warn=_warn)
        except ckpt.CheckpointError as e:
            raise UserError(f"resume={run_dir}: {e}") from None
        start_chunk = int(progress["chunk"]) + 1
        resume_epoch = int(progress["epoch"])
        skipped = [s for s in ckpt.checkpoint_steps(run_dir) if s > step]
        if resume_epoch >= config.num_epochs and not skipped:
            return _already_finished(run_dir, resume_epoch, config)
    # WRITE THE RUN DIRECTORY
    if not cfg.resume and cfg.overwrite:
        for m in ("checkpoints", "tb", "metrics.csv", "summary.json", "learning_curve.png"):
            p = run_dir / m
            shutil.rmtree(p) if p.is_dir() else p.unlink(missing_ok=True)
    if skipped:
        moved = ckpt.set_aside(run_dir, newer_than=step)
        _warn(
            f"resuming from the older checkpoint {step}: newer checkpoint(s) {skipped} are "
            f"unreadable (kept as {', '.join(m.name for m in moved)}); metrics.csv rows after "
            f"epoch {resume_epoch} are dropped and recomputed"
        )
    if cfg.resume:
        print(f"resuming {run_dir} from epoch {resume_epoch} (checkpoint {step})")
    run_dir.mkdir(parents=True, exist_ok=True)
    ckpt.write_atomic(run_dir / "config.yaml", OmegaConf.to_yaml(cfg))
    ckpt.write_atomic(run_dir / "train_config.json", json.dumps(config.to_dict(), indent=2))
    print(f"run directory: {run_dir.absolute()}")
    if not cfg.resume:
        state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    if warm is not None:
        state = ckpt.apply_warm_start(state, warm)
        print(f"networks from {cfg.init_from} (epoch {warm_info['epoch']}, "
              f"{warm_info['train_steps']:,} steps): {', '.join(sorted(warm))}")  # fmt: skip

    from experiments.logger import RunLogger

    runs = range(config.num_runs)
    seeds = [config.run_seed(r) for r in runs]
    ratios = [config.ratios[r % len(config.grid)] for r in runs]
    values = [{k: v for k, v in config.run_values(r).items() if k != "lfd.ratio"} for r in runs]
    logger = RunLogger(
        run_dir, seeds, ratios, config.steps_per_epoch, cfg.logging.tensorboard, resume_epoch,
        values,
    )  # fmt: skip
    saver = ckpt.Checkpointer(run_dir, keep=cfg.logging.keep_checkpoints)
    n_chunks = config.num_epochs // config.chunk_epochs
    total_steps = config.num_epochs * config.steps_per_epoch
    bar = None
    if cfg.logging.progress:
        from tqdm import tqdm

        bar = tqdm(
            total=total_steps,
            initial=start_chunk * config.chunk_epochs * config.steps_per_epoch,
            unit="step",
            unit_scale=True,
            dynamic_ncols=True,
            file=sys.stdout,
        )
    stop = {"signal": None, "time_limit": False}

    def on_signal(signum, _frame):
        stop["signal"] = signum
        signal.signal(signum, signal.SIG_DFL)  # a second signal kills at once
        print(f"\nsignal {signum}: finishing the current chunk, then checkpointing", flush=True)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    last_saved = {"chunk": start_chunk - 1, "epoch": resume_epoch}
    last_logged = {"res": None}
    first = {"s": None}  # time to the first finished chunk, compile included
    t_start = time.perf_counter()

    def save(res, st):
        saver.save(
            res.epoch_end,
            st,
            config,
            {"chunk": res.chunk, "epoch": res.epoch_end, "env_steps": res.env_steps},
        )
        last_saved["chunk"], last_saved["epoch"] = res.chunk, res.epoch_end

    def on_chunk(res, st):
        logger.log_chunk(res)
        if last_logged["res"] is None:
            first["s"] = time.perf_counter() - t_start
        last_logged["res"] = res
        if limit is not None and time.perf_counter() - t_start >= limit:
            stop["time_limit"] = True
        if (
            (res.chunk + 1) % cfg.logging.checkpoint_every == 0
            or res.chunk == n_chunks - 1
            or stop["signal"]
            or stop["time_limit"]
        ):
            save(res, st)
        if bar is not None:
            ev = res.eval_metrics.get("eval/episode_reward")
            tr = res.metrics["train/episode_return"][:, -1]
            sps = config.steps_per_epoch * config.chunk_epochs * config.num_runs / res.seconds
            post = {"steps/s": f"{sps:,.0f}"}
            post["train_return"] = f"{float(jax.numpy.nanmean(tr)):.1f}" if tr.size else "-"
            if ev is not None:
                post["eval_return"] = f"{float(ev.mean()):.1f}"
            if "lfd/selected_frac" in res.metrics:
                post["lfd_sel"] = f"{float(res.metrics['lfd/selected_frac'][:, -1].mean()):.2f}"
            bar.set_postfix(post)
            bar.update(config.chunk_epochs * config.steps_per_epoch)

    code, error = 0, None
    print("compiling the training chunk (the first one waits for it) ...", flush=True)
    try:
        state, _ = run_chunks(
            trainer,
            state,
            start_chunk=start_chunk,
            num_chunks=n_chunks,
            on_chunk=on_chunk,
            should_stop=lambda: bool(stop["signal"] or stop["time_limit"]),
        )
        res = last_logged["res"]
        if stop["signal"] and res is not None and last_saved["chunk"] != res.chunk:
            save(res, state)  # the signal came after this chunk's checkpoint decision
    except NonFiniteError as e:
        ep = last_saved["epoch"]
        kept = "no checkpoint" if ep is None else f"checkpoint {ep} in {run_dir / 'checkpoints'}"
        error = str(e)
        print(
            f"\nerror: {e}. Kept untouched: {kept} and metrics.csv up to the last good chunk; "
            f"once the cause is fixed, resume={run_dir} continues from it",
            file=sys.stderr,
        )
        code = 3
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if bar is not None:
            bar.close()
        saver.close()
        logger.close()
    png = logger.plot(title=f"{config.env}: {run_dir.name}") if cfg.logging.plot else None
    last = last_logged["res"]
    status = "interrupted" if stop["signal"] else ("time_limit" if stop["time_limit"] else "done")
    status = "nonfinite" if code == 3 else status
    summary = {
        "run_dir": str(run_dir.absolute()),
        "env": config.env,
        "epochs": last.epoch_end if last else resume_epoch,
        "env_steps_per_run": last.env_steps if last else None,
        "wall_s": time.perf_counter() - t_start,
        "interrupted": stop["signal"] is not None,
        "status": status,
        "error": error,
        "last_checkpoint": last_saved["epoch"],
        "eval_return": {k: v.tolist() for k, v in last.eval_metrics.items()} if last else {},
        "first_chunk_s": first["s"],
        "compilation_cache": None
        if cache is None
        else {
            "dir": str(Path(cfg.compilation_cache_dir).expanduser()),
            **{k: round(cache[k] - cache_start[k], 3) for k in cache},
        },
    }
    ckpt.write_atomic(run_dir / "summary.json", json.dumps(summary, indent=2))
    if stop["signal"] and code == 0:
        print(
            f"interrupted by signal {stop['signal']} after epoch {summary['epochs']} "
            f"(checkpoint {last_saved['epoch']}); continue with: "
            f"python -m experiments.run resume={run_dir}"
        )
    if summary["status"] == "time_limit":
        print(
            f"time limit of {limit:g} s reached after epoch {summary['epochs']} "
            f"(checkpoint {last_saved['epoch']}); continue with: "
            f"python -m experiments.run resume={run_dir}"
        )
    print(
        f"results: {run_dir.absolute()} (metrics.csv, checkpoints/, "
        f"{'learning_curve.png, ' if png else ''}tb/, summary.json)"
    )
    if first["s"] is not None:
        c = summary["compilation_cache"]
        how = (
            "" if c is None else f"; compilation cache: {c['hits']} loaded, {c['written']} written"
        )
        print(f"first chunk after {first['s']:.1f} s (compile included{how})")
    if last and "eval/episode_reward" in last.eval_metrics:
        r = np.asarray(last.eval_metrics["eval/episode_reward"])
        print(f"final eval return: {r.mean():.2f} ± {r.std():.2f} over {len(r)} run(s)")
        by_method: dict[str, list[int]] = {}
        for i in runs:
            by_method.setdefault(logger.method_of(i), []).append(i)
        if len(by_method) > 1:
            for name, idx in by_method.items():
                v = r[idx]
                print(f"  {name}: {v.mean():.2f} ± {v.std():.2f} ({len(idx)} runs)")
        if demo_info.get("expert_return") is not None:
            print(f"  the demonstrations ({demo_info['path']}, {demo_info['episodes']} episodes) "
                  f"return {demo_info['expert_return']:.1f} per episode")  # fmt: skip
    summary["exit_code"] = code
    return summary


def cli(argv: list[str] | None = None) -> None:
    """``python -m experiments.run KEY=VALUE ...``: bad input is one ``error:`` line, exit 2.
    Hydra's own flags (``--cfg job``, ``--help``, ``-m``) go to Hydra's entry point."""
    argv = sys.argv[1:] if argv is None else argv
    if any(a.startswith("-") for a in argv):
        return main()
    protect_stdout()
    summary = run_compose_app("config", lambda cfg: train(cfg, overrides=argv), argv)
    if summary["exit_code"]:
        raise SystemExit(summary["exit_code"])


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    protect_stdout()
    try:
        summary = train(cfg)
    except UserError as e:
        fail(str(e))
    if summary["exit_code"]:
        raise SystemExit(summary["exit_code"])


if __name__ == "__main__":
    cli()

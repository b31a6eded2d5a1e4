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
import jax
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from demoppo_jax import checkpoint as ckpt
from demoppo_jax.config import flatten
from demoppo_jax.experiments import schema
from demoppo_jax.experiments.common import (
    UserError,
    cache_counts,
    fail,
    load_demo_frames,
    protect_stdout,
    run_compose_app,
    set_precision,
    use_compilation_cache,
)

schema.register()

# Keys a resumed run may change: they do not alter the training computation (the TrainConfig
# keys of checkpoint.RESUMABLE_CHANGES are top-level run-config keys of the same name).
RESUME_MUTABLE = (*ckpt.RESUMABLE_CHANGES, "logging.", "resume", "overwrite", "time_limit_s",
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


def _clock(seconds: float) -> str:
    """12.3 -> "0:12", 3725 -> "1:02:05"."""
    m, sec = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


def train(cfg: DictConfig, overrides: list[str] | None = None) -> dict:
    """Runs the whole job described by a composed config. Returns the summary dict."""
    overrides = _hydra_overrides() if overrides is None else overrides
    return RunSession(cfg, overrides).run()


class RunSession:
    """One training job as named steps. ``check`` raises every user error before the run
    directory is written or anything compiled; then ``write_run_dir``, ``init_state``,
    ``open_outputs``, ``train_chunks`` and ``finish`` train and report."""

    def __init__(self, cfg: DictConfig, overrides: list[str]):
        self.cfg, self.overrides = cfg, overrides
        self.demo_info: dict = {}  # records demos/<env>/expert.npz once if the env ships an expert
        self.warm, self.warm_info = None, None
        self.start_chunk, self.resume_epoch, self.step, self.skipped = 0, None, None, []
        self.stop_signal, self.time_limit_hit = None, False
        self.last = None  # the last logged chunk's result
        self.first_chunk_s = None  # time to the first finished chunk, compile included
        self.code, self.error = 0, None

    def run(self) -> dict:
        """All steps in order; the summary dict (``exit_code`` included)."""
        self.check()
        if self.already_finished():
            return _already_finished(self.run_dir, self.resume_epoch, self.config)
        self.write_run_dir()
        self.init_state()
        self.open_outputs()
        self.train_chunks()
        return self.finish()

    # checks

    def check(self) -> None:
        """Config, checkpoint, run directory, demos, trainer, init_from= and resume= state."""
        self.resolve_config()
        self.build_config()
        self.check_checkpoint()
        self.run_dir = prepare_run_dir(self.cfg)
        self.load_demos()
        self.build_trainer()
        self.load_warm_start()
        self.restore()

    def resolve_config(self) -> None:
        """The saved config on resume=, matmul precision, compilation cache and time limit."""
        if self.cfg.resume:
            self.cfg = resolve_resume(self.cfg, self.overrides)
        set_precision(self.cfg.matmul_precision)
        use_compilation_cache(self.cfg.get("compilation_cache_dir"))
        self.cache_start = cache_counts()
        self.limit = self.cfg.get("time_limit_s")
        if self.limit is not None and not self.limit > 0:
            raise UserError(
                f"time_limit_s must be > 0 seconds (or null for none), got {self.limit!r}"
            )

    def build_config(self) -> None:
        """The validated TrainConfig and its env."""
        import re

        from demoppo_jax import envs, guidance
        from demoppo_jax.config import ConfigError
        from demoppo_jax.train import make_env

        if any(re.fullmatch(r"\+*lfd_sweep=\[\s*\]", o.strip()) for o in self.overrides):
            raise UserError(
                "lfd_sweep=[] sweeps nothing (it would train one run at lfd.ratio): list the "
                "ratios, e.g. lfd_sweep=[0,0.4], or leave it out"
            )
        try:
            self.config = schema.to_train_config(self.cfg)
            self.config.validate()
            guidance.validate(self.config)
            if self.config.env not in envs.names():
                raise UserError(
                    f"unknown env {self.config.env!r}; valid names: {', '.join(envs.names())}"
                )
            self.env = make_env(self.config)
        except (ConfigError, ValueError, TypeError) as e:
            raise UserError(str(e)) from None

    def check_checkpoint(self) -> None:
        """On resume=, the checkpoint must belong to this exact training computation."""
        resume = self.cfg.resume
        if not resume:
            return
        if not ckpt.checkpoint_steps(resume):
            where = Path(resume) / "checkpoints"
            raise UserError(
                f"resume={resume}: no checkpoint in {where} (the run stopped before its first "
                f"one); start it again with logging.run_dir={resume} overwrite=true"
            )
        try:
            saved_cfg = ckpt.read_config(resume)
        except ckpt.CheckpointError as e:
            raise UserError(f"resume={resume}: {e}") from None
        mism = ckpt.config_mismatch(saved_cfg, self.config)
        if mism:
            raise UserError(
                f"checkpoint in {resume} belongs to another config; "
                "mismatching keys: " + "; ".join(mism)
            )
        self.check_metrics_cover(Path(resume), ckpt.checkpoint_steps(resume)[-1])

    def check_metrics_cover(self, run_dir: Path, epoch: int) -> None:
        """metrics.csv must hold every run's rows up to the checkpoint's epoch: rows cut off
        (a truncated file) cannot be rebuilt from a checkpoint, and a resumed run would leave
        the gap in every report built on it."""
        from demoppo_jax.experiments.logger import logged_epochs

        path = run_dir / "metrics.csv"
        if not path.exists():
            return
        logged = logged_epochs(path)
        for run in range(self.config.num_runs):
            missing = sorted(set(range(1, epoch + 1)) - logged.get(run, set()))
            if missing:
                gap = f"{missing[0]}" + (f"-{missing[-1]}" if len(missing) > 1 else "")
                raise UserError(
                    f"resume={run_dir}: metrics.csv lacks epoch(s) {gap} of run {run} "
                    f"({len(missing)} of the {epoch} that checkpoint {epoch} covers: the file was "
                    "cut off); they cannot be rebuilt from a checkpoint. Restore metrics.csv "
                    f"from a copy, or start again with logging.run_dir={run_dir} overwrite=true"
                )

    def load_demos(self) -> None:
        self.demos = load_demo_frames(self.config, self.env, self.demo_info)

    def build_trainer(self) -> None:
        from demoppo_jax.train import make_train

        try:
            self.trainer = make_train(self.config, demos=self.demos, env=self.env)
        except ValueError as e:
            raise UserError(str(e)) from None

    def _abstract_state(self):
        return self.trainer.abstract_state()

    def load_warm_start(self) -> None:
        """init_from=: the saved networks (a resumed run restores its own instead)."""
        if not self.cfg.get("init_from") or self.cfg.resume:
            return
        try:
            self.warm, self.warm_info = ckpt.load_warm_start(
                self.cfg.init_from, self._abstract_state()
            )
        except ckpt.CheckpointError as e:
            raise UserError(f"init_from={self.cfg.init_from}: {e}") from None

    def restore(self) -> None:
        """On resume=, the state and progress of the newest readable checkpoint."""
        if not self.cfg.resume:
            return
        abstract = self._abstract_state()
        if self.trainer.mesh is not None:
            shard = self.trainer.state_shardings(abstract)
            abstract = jax.tree.map(
                lambda a, s: jax.ShapeDtypeStruct(a.shape, a.dtype, sharding=s), abstract, shard
            )
        try:
            self.state, progress, self.step = ckpt.restore(self.run_dir, abstract, warn=_warn)
        except ckpt.CheckpointError as e:
            raise UserError(f"resume={self.run_dir}: {e}") from None
        self.resume_epoch, config = int(progress["epoch"]), self.config
        c = config.chunk_epochs  # min(epochs_per_chunk, the run's epochs): longer when extended
        if self.resume_epoch < config.num_epochs and self.resume_epoch % c:
            # a run shorter than one chunk, extended: it continues in chunks of its own length
            # (an epoch's result does not depend on the chunk it runs in; the total rounds up
            # to whole chunks, as always)
            import dataclasses

            self.config = config = dataclasses.replace(config, epochs_per_chunk=self.resume_epoch)
            self.build_trainer()
            c = config.chunk_epochs
            steps = config.num_epochs * config.steps_per_epoch
            print(f"the run has {self.resume_epoch} epoch(s), fewer than one chunk: it continues "
                  f"in chunks of {c} to {config.num_epochs} epochs ({steps:,} env steps per run)")
        self.start_chunk = self.resume_epoch // c
        self.skipped = [s for s in ckpt.checkpoint_steps(self.run_dir) if s > self.step]

    def already_finished(self) -> bool:
        """resume= of a run that trained all its epochs (and skipped no newer checkpoint)."""
        epoch = self.resume_epoch
        return epoch is not None and epoch >= self.config.num_epochs and not self.skipped

    # writes

    def write_run_dir(self) -> None:
        """Clears it on overwrite=, sets unreadable checkpoints aside, writes the configs."""
        cfg, run_dir = self.cfg, self.run_dir
        if not cfg.resume and cfg.overwrite:
            for m in ("checkpoints", "tb", "metrics.csv", "summary.json", "learning_curve.png"):
                p = run_dir / m
                shutil.rmtree(p) if p.is_dir() else p.unlink(missing_ok=True)
        if self.skipped:
            moved = ckpt.set_aside(run_dir, newer_than=self.step)
            _warn(
                f"resuming from the older checkpoint {self.step}: newer checkpoint(s) "
                f"{self.skipped} are unreadable (kept as {', '.join(m.name for m in moved)}); "
                f"metrics.csv rows after epoch {self.resume_epoch} are dropped and recomputed"
            )
        if cfg.resume:
            print(f"resuming {run_dir} from epoch {self.resume_epoch} (checkpoint {self.step})")
        run_dir.mkdir(parents=True, exist_ok=True)
        ckpt.write_atomic(run_dir / "config.yaml", OmegaConf.to_yaml(cfg))
        config_json = json.dumps(self.config.to_dict(), indent=2)
        ckpt.write_atomic(run_dir / "train_config.json", config_json)
        print(f"run directory: {run_dir.absolute()}")

    def init_state(self) -> None:
        """A fresh state (unless restored), with the init_from= networks if any."""
        trainer, warm, info = self.trainer, self.warm, self.warm_info
        if not self.cfg.resume:
            self.state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
        if warm is not None:
            self.state = ckpt.apply_warm_start(self.state, warm)
            print(f"networks from {self.cfg.init_from} (epoch {info['epoch']}, "
                  f"{info['train_steps']:,} steps): {', '.join(sorted(warm))}")  # fmt: skip

    def open_outputs(self) -> None:
        """Metrics logger, checkpointer and (logging.progress) the progress bar."""
        from demoppo_jax.experiments.logger import RunLogger

        cfg, config = self.cfg, self.config
        runs = range(config.num_runs)
        seeds = [config.run_seed(r) for r in runs]
        ratios = [config.ratios[r % len(config.grid)] for r in runs]
        values = [
            {**({"variant": config.run_variant(r)} if config.variants else {}),
             **{k: v for k, v in config.run_values(r).items() if k != "lfd.ratio"}}
            for r in runs
        ]  # fmt: skip
        from demoppo_jax.guidance import label

        self.logger = RunLogger(
            self.run_dir, seeds, ratios, config.steps_per_epoch, cfg.logging.tensorboard,
            self.resume_epoch, values, label(config.lfd.method),
        )  # fmt: skip
        self.saver = ckpt.Checkpointer(self.run_dir, keep=cfg.logging.keep_checkpoints)
        self.n_chunks = config.num_epochs // config.chunk_epochs
        self.bar = None
        if cfg.logging.progress:
            from tqdm import tqdm

            self.bar = tqdm(
                total=config.num_epochs * config.steps_per_epoch,
                initial=self.start_chunk * config.chunk_epochs * config.steps_per_epoch,
                unit="step",
                unit_scale=True,
                dynamic_ncols=True,
                file=sys.stdout,
                # no tqdm rate or ETA: both would count the first chunk's compile in
                bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}{postfix}]",
            )

    # the chunk loop

    def train_chunks(self) -> None:
        """Runs the remaining chunks; SIGINT/SIGTERM and the time limit stop after a chunk,
        with a checkpoint. Non-finite values end it with exit code 3."""
        from demoppo_jax.loop import NonFiniteError, run_chunks

        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        self.saved_chunk, self.saved_epoch = self.start_chunk - 1, self.resume_epoch
        self.t_start = time.perf_counter()
        wakeup = self._stop_at_once_until_first_chunk()
        print("compiling the training chunk (the first one waits for it) ...", flush=True)
        try:
            self.state, _ = run_chunks(
                self.trainer,
                self.state,
                start_chunk=self.start_chunk,
                num_chunks=self.n_chunks,
                on_chunk=self._on_chunk,
                should_stop=lambda: bool(self.stop_signal or self.time_limit_hit),
            )
            res = self.last
            # a signal that came after this chunk's checkpoint decision
            if self.stop_signal and res is not None and self.saved_chunk != res.chunk:
                self._save(res, self.state)
        except NonFiniteError as e:
            ep, where = self.saved_epoch, self.run_dir / "checkpoints"
            kept = "no checkpoint" if ep is None else f"checkpoint {ep} in {where}"
            self.error = str(e)
            print(
                f"\nerror: {e}. Kept untouched: {kept} and metrics.csv up to the last good chunk; "
                f"once the cause is fixed, resume={self.run_dir} continues from it",
                file=sys.stderr,
            )
            self.code = 3
        finally:
            for s, h in old.items():
                signal.signal(s, h)
            signal.set_wakeup_fd(wakeup)
            for sock in self._wakeup:
                sock.close()
            if self.bar is not None:
                self.bar.close()
            self.saver.close()
            self.logger.close()

    def _stop_at_once_until_first_chunk(self):
        """Until the first chunk of this process has finished there is nothing new to save, and a
        Python signal handler would only run once the compile returns (minutes): a signal then
        ends the process at once, from a thread woken by ``signal.set_wakeup_fd``. Returns the
        previous wakeup fd (restored after the loop)."""
        import socket
        import threading

        r, w = socket.socketpair()
        w.setblocking(False)
        previous = signal.set_wakeup_fd(w.fileno())
        self._wakeup = (r, w)

        def watch():
            while True:
                data = r.recv(1)
                if not data or self.last is not None:
                    return
                if data[0] in (signal.SIGINT, signal.SIGTERM):
                    kept = ("nothing was saved" if self.saved_epoch is None else
                            f"checkpoint {self.saved_epoch} is kept")  # fmt: skip
                    try:
                        print(f"\nsignal {data[0]} before the first chunk finished: stopping "
                              f"now ({kept}; resume={self.run_dir} continues)", flush=True)
                    except (OSError, ValueError):  # stdout gone (| tee, then Ctrl-C)
                        pass
                    os._exit(128 + data[0])

        threading.Thread(target=watch, daemon=True).start()
        return previous

    def _on_signal(self, signum, _frame) -> None:
        self.stop_signal = signum
        signal.signal(signum, signal.SIG_DFL)  # a second signal kills at once
        print(f"\nsignal {signum}: finishing the current chunk, then checkpointing", flush=True)

    def _save(self, res, state) -> None:
        progress = {"chunk": res.chunk, "epoch": res.epoch_end, "env_steps": res.env_steps}
        self.saver.save(res.epoch_end, state, self.config, progress)
        self.saved_chunk, self.saved_epoch = res.chunk, res.epoch_end

    def _on_chunk(self, res, state) -> None:
        self.logger.log_chunk(res)
        if self.last is None:
            self.first_chunk_s = time.perf_counter() - self.t_start
        self.last = res
        if self.limit is not None and time.perf_counter() - self.t_start >= self.limit:
            self.time_limit_hit = True
        if self._checkpoint_due(res):
            self._save(res, state)
        if self.bar is not None:  # last: a signal from here on is saved after the loop
            self._show_progress(res)

    def _checkpoint_due(self, res) -> bool:
        return bool(
            (res.chunk + 1) % self.cfg.logging.checkpoint_every == 0
            or res.chunk == self.n_chunks - 1
            or self.stop_signal
            or self.time_limit_hit
        )

    def _show_progress(self, res) -> None:
        config = self.config
        ev = res.eval_metrics.get("eval/episode_reward")
        tr = res.metrics["train/episode_return"][:, -1]
        sps = config.steps_per_epoch * config.chunk_epochs * config.num_runs / res.seconds
        post = {"steps/s": f"{sps:,.0f}"}
        finite = np.isfinite(np.asarray(tr))  # no episode ended in some run's last epoch: NaN
        mean_tr = float(np.asarray(tr)[finite].mean()) if finite.any() else None
        post["train_return"] = "-" if mean_tr is None else f"{mean_tr:.1f}"
        if ev is not None:
            post["eval_return"] = f"{float(ev.mean()):.1f}"
        guided = np.asarray([config.ratios[r % len(config.grid)] > 0
                             for r in range(config.num_runs)])  # fmt: skip
        if "lfd/selected_frac" in res.metrics and guided.any():  # the guided runs' mean only
            sel = np.asarray(res.metrics["lfd/selected_frac"][:, -1])[guided]
            post["lfd_sel"] = f"{float(sel.mean()):.2f}"
        # the time left at this chunk's pace (tqdm's own rate counts the first compile in)
        left = (config.num_epochs - res.epoch_end) * config.steps_per_epoch * config.num_runs
        post["eta"] = _clock(left / sps) if sps > 0 else "-"
        self.bar.set_postfix(post)
        self.bar.update(config.chunk_epochs * config.steps_per_epoch)

    # the end

    def status(self) -> str:
        if self.code == 3:
            return "nonfinite"
        if self.stop_signal:
            return "interrupted"
        return "time_limit" if self.time_limit_hit else "done"

    def summary(self) -> dict:
        """summary.json's content."""
        last, cache = self.last, cache_counts()
        return {
            "run_dir": str(self.run_dir.absolute()),
            "env": self.config.env,
            "epochs": last.epoch_end if last else self.resume_epoch,
            "env_steps_per_run": last.env_steps if last else None,
            "wall_s": time.perf_counter() - self.t_start,
            "interrupted": self.stop_signal is not None,
            "status": self.status(),
            "error": self.error,
            "last_checkpoint": self.saved_epoch,
            "eval_return": {k: v.tolist() for k, v in last.eval_metrics.items()} if last else {},
            "first_chunk_s": self.first_chunk_s,
            "compilation_cache": None
            if cache is None
            else {
                "dir": str(Path(self.cfg.compilation_cache_dir).expanduser()),
                **{k: round(cache[k] - self.cache_start[k], 3) for k in cache},
            },
        }

    def finish(self) -> dict:
        """Plots the learning curve, writes summary.json and prints where things are."""
        run_dir = self.run_dir
        png = (
            self.logger.plot(title=f"{self.config.env}: {run_dir.name}")
            if self.cfg.logging.plot
            else None
        )
        summary = self.summary()
        ckpt.write_atomic(run_dir / "summary.json", json.dumps(summary, indent=2))
        resume_hint = (
            f"(checkpoint {self.saved_epoch}); continue with: "
            f"python -m experiments.run resume={run_dir}"
        )
        if self.stop_signal and self.code == 0:
            print(
                f"interrupted by signal {self.stop_signal} after epoch {summary['epochs']} "
                + resume_hint
            )
        if summary["status"] == "time_limit":
            print(
                f"time limit of {self.limit:g} s reached after epoch {summary['epochs']} "
                + resume_hint
            )
        print(
            f"results: {run_dir.absolute()} (metrics.csv, checkpoints/, "
            f"{'learning_curve.png, ' if png else ''}tb/, summary.json)"
        )
        c = summary["compilation_cache"]
        how = ""
        if c:
            how = (f"; compilation cache: {c['hits']} loaded, {c['written']} written; "
                   f"stored executables: {c['executables_loaded']} loaded, "
                   f"{c['executables_stored']} new")  # fmt: skip
        if self.first_chunk_s is not None:
            print(f"first chunk after {self.first_chunk_s:.1f} s (compile included{how})")
        self._print_eval()
        summary["exit_code"] = self.code
        return summary

    def _print_eval(self) -> None:
        """The final eval return: over all runs, per method, and the demonstrations'."""
        last = self.last
        if not (last and "eval/episode_reward" in last.eval_metrics):
            return
        r = np.asarray(last.eval_metrics["eval/episode_reward"])
        print(f"final eval return: {r.mean():.2f} ± {r.std():.2f} over {len(r)} run(s)")
        by_method: dict[str, list[int]] = {}
        for i in range(self.config.num_runs):
            by_method.setdefault(self.logger.method_of(i), []).append(i)
        if len(by_method) > 1:
            for name, idx in by_method.items():
                v = r[idx]
                print(f"  {name}: {v.mean():.2f} ± {v.std():.2f} ({len(idx)} runs)")
        info = self.demo_info
        if info.get("expert_return") is not None:
            print(f"  the demonstrations ({info['path']}, {info['episodes']} episodes) "
                  f"return {info['expert_return']:.1f} per episode")  # fmt: skip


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

"""experiments.run's run directory and resume: the directory checked, the checkpoint and
metrics.csv a resumed run continues from, init_from= networks, and the directory's writes.
Steps of ``experiments.run.RunSession``."""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from pathlib import Path

import jax
from omegaconf import DictConfig, OmegaConf

from demoppo_jax import checkpoint as ckpt
from demoppo_jax.experiments.common import UserError

RUN_MARKERS = ("config.yaml", "metrics.csv", "checkpoints")
MIN_FREE_BYTES = 200 * 2**20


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


class RunDirSteps:
    """RunSession's run directory steps: checks on resume=, restore, warm start, writes."""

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
            print(
                f"the run has {self.resume_epoch} epoch(s), fewer than one chunk: it continues "
                f"in chunks of {c} to {config.num_epochs} epochs ({steps:,} env steps per run)"
            )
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
        """A fresh state (unless restored), with the init_from= networks if any. The first
        chunk's programs compile beside init, in threads (``init_runs_ahead``)."""
        trainer, warm, info = self.trainer, self.warm, self.warm_info
        if not self.cfg.resume:
            self.state = trainer.init_runs_ahead(trainer.run_keys(), trainer.run_ratios())
        if warm is not None:
            self.state = ckpt.apply_warm_start(self.state, warm)
            print(f"networks from {self.cfg.init_from} (epoch {info['epoch']}, "
                  f"{info['train_steps']:,} steps): {', '.join(sorted(warm))}")  # fmt: skip

"""Train PPO / DemoPPO: ``python -m experiments.run env=ant lfd.ratio=0.2``.

Everything is validated before anything compiles or is written; results go to the run
directory (printed at start and end): config.yaml, metrics.csv, tb/, checkpoints/,
learning_curve.png, summary.json.

RunSession's steps live by concern: run_config (the config, resume='s stored one included, to
the trainer), run_dir (the run directory, checkpoint checks, restore, warm start, writes) and
run_loop (the chunk loop, signals, checkpoints, progress, summary and printed results).
"""

from __future__ import annotations

import shutil  # noqa: F401 - tests patch run.shutil.disk_usage (run_dir's free-space check)
import sys
import time

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from demoppo_jax.experiments import schema
from demoppo_jax.experiments.common import (
    UserError,
    exit_after,
    fail,
    protect_stdout,
    run_compose_app,
)
from demoppo_jax.experiments.run_config import (
    RESUME_MUTABLE,
    RESUME_TAKEN,
    ConfigSteps,
    resolve_resume,
)
from demoppo_jax.experiments.run_dir import (
    MIN_FREE_BYTES,
    RUN_MARKERS,
    RunDirSteps,
    _already_finished,
    prepare_run_dir,
)
from demoppo_jax.experiments.run_loop import HostLoop

schema.register()

# the CLI's public names, wherever they live
__all__ = ["MIN_FREE_BYTES", "RESUME_MUTABLE", "RESUME_TAKEN", "RUN_MARKERS", "RunSession", "cli",
           "main", "prepare_run_dir", "resolve_resume", "train"]  # fmt: skip


def _hydra_overrides() -> list[str]:
    try:
        return list(HydraConfig.get().overrides.task)
    except ValueError:
        return []


def train(cfg: DictConfig, overrides: list[str] | None = None) -> dict:
    """Runs the whole job described by a composed config. Returns the summary dict."""
    overrides = _hydra_overrides() if overrides is None else overrides
    return RunSession(cfg, overrides).run()


class RunSession(ConfigSteps, RunDirSteps, HostLoop):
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
        # from here (after the imports) to the first finished chunk: config, env, init, compile
        self.t_session = time.perf_counter()
        self.first_chunk_s = None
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


def entry() -> None:
    """The ``demoppo-run`` script and ``python -m experiments.run``."""
    exit_after(cli)


if __name__ == "__main__":
    entry()

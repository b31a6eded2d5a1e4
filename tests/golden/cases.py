"""The golden runs: 3 chunks of one epoch each, hopper, ``preset=tiny``, seed 0, the shipped
demonstrations; one per method (``lfd=`` group) as its YAML group defines it."""

from __future__ import annotations

import csv
from pathlib import Path

from hydra import compose, initialize_config_dir

from demoppo_jax.experiments import run as run_cli

CONF = str((Path(run_cli.__file__).parent / "conf").absolute())
BASE = ["env=hopper", "preset=tiny", "logging.progress=false", "logging.tensorboard=false",
        "logging.plot=false", "compilation_cache_dir=null", "epochs_per_chunk=1",
        "num_eval_envs=1", "env.episode_length=16", "total_steps=96",
        "ppo.unroll_length=16", "lfd.kmeans_max_points=32", "lfd.bc_steps=5",
        "lfd.bc_batch=8"]  # fmt: skip
CASES = {
    "ppo": ["lfd.ratio=0"],
    "calibrated": ["lfd.ratio=0.4"],
    "paper": ["lfd=paper", "lfd.ratio=0.2"],
    "bc_aux": ["lfd=bc_aux", "lfd.ratio=0.4"],
    "dapg": ["lfd=dapg", "lfd.ratio=0.4"],
    "bc_init": ["lfd=bc_init", "lfd.ratio=0.4"],
}


def run_case(name: str, run_dir: Path) -> list[dict]:
    overrides = BASE + CASES[name] + [f"logging.run_dir={run_dir}"]
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("config", overrides=overrides)
        summary = run_cli.train(cfg, overrides=overrides)
    assert summary["exit_code"] == 0, summary
    with (run_dir / "metrics.csv").open() as f:
        return list(csv.DictReader(f))

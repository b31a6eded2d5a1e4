"""Every default is written once: the library dataclasses (demoppo_jax.config) and, for CLI-only
keys, experiments/schema.py. The Hydra schema is generated from them, and a YAML file of
experiments/conf may only carry values that differ from the defaults of its package."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml
from omegaconf import OmegaConf

from demoppo_jax.config import LfDConfig, PPOConfig, TrainConfig
from demoppo_jax.experiments import schema

CONF = Path(schema.__file__).parent / "conf"
DEFAULTS = OmegaConf.to_container(OmegaConf.structured(schema.RunSchema))


def _package(path: Path) -> str | None:
    first = path.read_text().splitlines()[0]
    return first.split("@package", 1)[1].strip() if "@package" in first else None


RUN_FILES = [CONF / "config.yaml"] + sorted(p for p in CONF.glob("*/*.yaml"))


@pytest.mark.parametrize("path", RUN_FILES, ids=lambda p: str(p.relative_to(CONF)))
def test_yaml_files_carry_only_changes(path):
    pkg = _package(path)
    data = yaml.safe_load(path.read_text()) or {}
    ref = DEFAULTS if pkg is None else DEFAULTS.get(pkg, {})
    copies = [
        k
        for k, v in data.items()
        if k not in ("defaults", "hydra", "preset", "name") and k in ref and ref[k] == v
    ]
    assert not copies, f"{path.name} repeats the default of {pkg or 'the run'}: {copies}"


@pytest.mark.parametrize("cls,group", [(PPOConfig, "ppo"), (LfDConfig, "lfd")])
def test_schema_defaults_are_the_library_defaults(cls, group):
    lib = {f.name: f.default for f in dataclasses.fields(cls)}
    lib = {k: list(v) if isinstance(v, tuple) else v for k, v in lib.items()}
    got = {k: v for k, v in DEFAULTS[group].items() if k != "preset"}
    assert got == lib


def test_run_keys_default_to_train_config():
    t = TrainConfig()
    for k in ("total_steps", "epochs_per_chunk", "seed", "seeds", "num_eval_envs", "num_devices"):
        assert DEFAULTS[k] == getattr(t, k), k
    assert DEFAULTS["env"]["diverged_obs_limit"] == t.diverged_obs_limit

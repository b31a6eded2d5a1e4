"""experiments.run's config resolution: the Hydra config (or, on resume=, the run's stored
one with this command's run-neutral overrides), then the validated TrainConfig, its env, demos
and trainer. Steps of ``experiments.run.RunSession``."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from demoppo_jax import checkpoint as ckpt
from demoppo_jax.config import flatten
from demoppo_jax.experiments import schema
from demoppo_jax.experiments.common import (
    UserError,
    cache_counts,
    load_demo_frames,
    set_precision,
    use_compilation_cache,
)

# Keys a resumed run may change: they do not alter the training computation (the TrainConfig
# keys of checkpoint.RESUMABLE_CHANGES are top-level run-config keys of the same name).
RESUME_MUTABLE = (*ckpt.RESUMABLE_CHANGES, "logging.", "resume", "overwrite", "time_limit_s",
                  "compilation_cache_dir")  # fmt: skip
# of those, the top-level settings this command's value replaces the saved one for
RESUME_TAKEN = tuple(
    k for k in RESUME_MUTABLE if not k.endswith(".") and k not in ("resume", "overwrite")
)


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


class ConfigSteps:
    """RunSession's config steps: ``cfg`` -> ``config``, ``env``, ``demos``, ``trainer``."""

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

    def load_demos(self) -> None:
        self.demos = load_demo_frames(self.config, self.env, self.demo_info)

    def build_trainer(self) -> None:
        from demoppo_jax.train import make_train

        try:
            self.trainer = make_train(self.config, demos=self.demos, env=self.env)
        except ValueError as e:
            raise UserError(str(e)) from None

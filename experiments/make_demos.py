"""Train an expert, evaluate it, record its deterministic policy into a demo dataset.

    python -m experiments.make_demos env=hopper                 # PPO expert (massive preset)
    python -m experiments.make_demos env=hopper expert.algo=sac # Brax SAC expert
    python -m experiments.make_demos env=hopper expert.checkpoint=runs/hopper/x  # record only
    python -m experiments.make_demos env=ant expert.checkpoint=demos/ant/expert_ppo/policy
    python -m experiments.make_demos env=jaka expert.algo=scripted  # hand-written expert
    python -m experiments.make_demos env=hopper expert.algo=sac \
        expert.checkpoint=demos/hopper/expert_sac mix.share=0.5 mix.policy=checkpoint \
        mix.checkpoint=runs/hopper/weak  # half of the episodes from a weak policy

The dataset goes to ``demos/<env>/expert.npz`` (``out=`` to change); the expert is kept in
``demos/<env>/expert_<algo>/`` so the demos can be regenerated (a PPO expert's policy alone is
also exported to ``expert_ppo/policy/``, a few hundred KB: ``expert.checkpoint=`` takes either).
The learning curve is saved as ``learning_curve.png`` there. An existing dataset or expert
directory is never replaced unless ``overwrite=true``.
"""

from __future__ import annotations

import inspect
import json
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from hydra import compose
from omegaconf import DictConfig, OmegaConf

from demoppo_jax.experiments import schema
from demoppo_jax.experiments.common import UserError, exit_after, run_compose_app, set_precision

# Mean return under which the expert is reported as weak (published SAC/PPO results on the
# Gym/Brax versions of these bodies reach well above these; the robots have no reference).
MIN_RETURN = {"hopper": 2500.0, "ant": 3000.0, "humanoid": 5000.0, "swimmer": 80.0}


def _train_ppo_expert(cfg: DictConfig, expert_dir: Path) -> Path:
    from demoppo_jax.experiments.run import train

    extra = list(cfg.expert.ppo_overrides)
    preset = [] if any(o.startswith("preset=") for o in extra) else ["preset=massive"]
    # The expert trains on exactly the env it is recorded on (episode length, env keys).
    env_ov = [f"env.episode_length={cfg.env.episode_length}"] if cfg.env.episode_length else []
    env_keys = OmegaConf.to_container(cfg.env.overrides, resolve=True)
    env_ov += [f"++env.overrides.{k}={json.dumps(v)}" for k, v in env_keys.items()]
    overrides = [
        f"env={cfg.env.name}",
        *env_ov,
        *preset,
        f"total_steps={cfg.expert.total_steps}",
        f"seed={cfg.seed}",
        f"logging.run_dir={expert_dir}",
        "overwrite=true",
        *extra,
    ]
    run_cfg = compose("config", overrides=overrides)
    summary = train(run_cfg, overrides=overrides)
    if summary["exit_code"]:
        raise UserError(f"expert training failed ({summary['status']}); see {expert_dir}")
    from demoppo_jax import checkpoint as ckpt

    # A small copy of the policy alone: demos can be re-recorded from it (expert.checkpoint=).
    print(f"policy exported to {ckpt.export_policy(expert_dir, expert_dir / 'policy')}")
    return expert_dir


def _ppo_policy(run_dir: Path):
    from demoppo_jax import checkpoint as ckpt

    fn, _, info = ckpt.load_policy(run_dir)
    return (lambda obs, key: fn(obs)), info["train_steps"]


def _train_sac_expert(cfg: DictConfig, env, expert_dir: Path) -> None:
    from brax.io import model
    from brax.training.agents.sac import train as sac
    from tqdm import tqdm

    expert_dir.mkdir(parents=True, exist_ok=True)
    s = cfg.expert.sac
    bar = tqdm(total=cfg.expert.total_steps, unit="step", unit_scale=True, desc="SAC expert")
    curve = []

    def progress(step, metrics):
        curve.append((int(step), float(metrics.get("eval/episode_reward", float("nan")))))
        bar.update(int(step) - bar.n)
        bar.set_postfix(eval_return=f"{curve[-1][1]:.1f}")

    from demoppo_jax.brax_compat import brax_jax_compat

    with brax_jax_compat():
        make_inf, params, _ = sac.train(
            environment=env,
            num_timesteps=cfg.expert.total_steps,
            episode_length=env.episode_length,
            num_envs=s.num_envs,
            batch_size=s.batch_size,
            learning_rate=s.learning_rate,
            discounting=s.discounting,
            reward_scaling=s.reward_scaling,
            grad_updates_per_step=s.grad_updates_per_step,
            min_replay_size=s.min_replay_size,
            max_replay_size=s.max_replay_size,
            normalize_observations=s.normalize_observations,
            num_evals=20,
            seed=cfg.seed,
            progress_fn=progress,
        )
    bar.close()
    model.save_params(str(expert_dir / "params.pkl"), params)
    meta = {
        "algo": "sac",
        "env": cfg.env.name,
        "train_steps": cfg.expert.total_steps,
        "sac": OmegaConf.to_container(s),
        "curve": curve,
    }
    (expert_dir / "expert.json").write_text(json.dumps(meta, indent=2))
    if curve:
        from demoppo_jax.experiments.logger import Curve, plot_curves

        x, y = zip(*curve)
        path = expert_dir / "learning_curve.png"
        plot_curves(path, [("", [Curve(x, y)])], "SAC expert", "eval episode return")


def _sac_policy(expert_dir: Path, env):
    from brax.io import model
    from brax.training.acme import running_statistics
    from brax.training.agents.sac import networks as sac_networks

    meta = json.loads((expert_dir / "expert.json").read_text())
    params = model.load_params(str(expert_dir / "params.pkl"))
    pre = running_statistics.normalize if meta["sac"]["normalize_observations"] else None
    kw = {"preprocess_observations_fn": pre} if pre else {}
    nets = sac_networks.make_sac_networks(env.observation_size, env.action_size, **kw)
    policy = sac_networks.make_inference_fn(nets)(params, deterministic=True)
    return (lambda obs, key: policy(obs, key)[0]), int(meta["train_steps"])


def make_demos(cfg: DictConfig) -> Path:
    import jax

    from demoppo_jax import demos, envs, recording

    set_precision("highest")
    name = cfg.env.name
    if name not in envs.names():
        raise UserError(f"unknown env {name!r}; valid names: {', '.join(envs.names())}")
    if cfg.expert.algo not in ("ppo", "sac", "scripted"):
        raise UserError(f"expert.algo must be 'ppo', 'sac' or 'scripted', got {cfg.expert.algo!r}")
    if cfg.episodes < 1:
        raise UserError(f"episodes must be >= 1, got {cfg.episodes}")
    if cfg.expert.total_steps < 1:
        raise UserError(f"expert.total_steps must be >= 1, got {cfg.expert.total_steps}")
    _check_mix(cfg.mix)
    scripted = envs.spec(name).scripted_expert
    if cfg.expert.algo == "scripted":
        if scripted is None:
            have = [n for n in envs.names() if envs.spec(n).scripted_expert is not None]
            raise UserError(
                f"expert.algo=scripted: env {name!r} has no scripted expert "
                f"(envs with one: {', '.join(have) or 'none'})"
            )
        if cfg.expert.checkpoint is not None:
            raise UserError("expert.checkpoint is for ppo/sac experts; a scripted one has none")
    script_kw = OmegaConf.to_container(cfg.expert.scripted)
    if script_kw:
        allowed = list(inspect.signature(scripted).parameters)[1:] if scripted else []
        bad = sorted(set(script_kw) - set(allowed))
        if cfg.expert.algo != "scripted" or bad:
            raise UserError(
                f"expert.scripted keys {bad or sorted(script_kw)} are not arguments of "
                f"{name}'s scripted expert (expert.algo=scripted; allowed: "
                f"{', '.join(allowed) or 'none'})"
            )
        nan = {
            k: v
            for k, v in script_kw.items()
            if isinstance(v, bool) or not isinstance(v, (int, float))
        }
        if nan:
            raise UserError(f"expert.scripted values must be numbers, got {nan}")
    overrides = dict(cfg.env.overrides)
    if cfg.env.episode_length:
        overrides["episode_length"] = cfg.env.episode_length
    env = envs.make(name, **overrides)
    out = Path(cfg.out) if cfg.out else demos.default_path(name)
    if out.suffix != ".npz":
        raise UserError(f"out must end in .npz, got {out}")
    algo = cfg.expert.algo
    expert_dir = Path(cfg.expert.checkpoint or cfg.expert.dir or out.parent / f"expert_{algo}")
    if out.exists() and not cfg.overwrite:
        raise UserError(
            f"out={out} exists; pass out=<another file>, or overwrite=true to replace it"
        )
    trains = algo != "scripted" and cfg.expert.checkpoint is None
    if trains and expert_dir.is_dir() and any(expert_dir.iterdir()) and not cfg.overwrite:
        raise UserError(
            f"{expert_dir} already holds an expert: record from it with "
            f"expert.checkpoint={expert_dir}, train another with expert.dir=<new dir>, or pass "
            "overwrite=true to replace it"
        )
    t0 = time.perf_counter()
    if algo == "scripted":
        try:
            policy, steps = scripted(env, **script_kw), 0
        except ValueError as e:
            raise UserError(f"expert.algo=scripted: {e}") from None
        expert_dir = Path(scripted.__module__.replace(".", "/") + ".py")  # recorded as its source
    elif cfg.expert.checkpoint is None:
        if algo == "ppo":
            _train_ppo_expert(cfg, expert_dir)
        else:
            _train_sac_expert(cfg, env, expert_dir)
    elif not expert_dir.exists():
        raise UserError(f"expert.checkpoint={expert_dir} does not exist")
    train_s = time.perf_counter() - t0
    if algo == "ppo":
        policy, steps = _ppo_policy(expert_dir)
    elif algo == "sac":
        policy, steps = _sac_policy(expert_dir, env)
    n_bad = round(cfg.mix.share * cfg.episodes)
    bad_policy, bad_info = (_bad_policy(cfg.mix, policy, env.action_size, name) if n_bad
                            else (None, {}))  # fmt: skip
    t1 = time.perf_counter()
    rec = recording.record_episodes(
        env,
        policy,
        num_episodes=cfg.episodes - n_bad,
        key=jax.random.PRNGKey(cfg.seed + 1),
        max_parallel=cfg.max_parallel,
        progress=True,
    )
    mix = {}
    if n_bad:
        bad = recording.record_episodes(
            env, bad_policy, num_episodes=n_bad,
            key=jax.random.PRNGKey(cfg.seed + 2), max_parallel=cfg.max_parallel, progress=True,
        )  # fmt: skip
        mix = {"share": float(cfg.mix.share), "policy": cfg.mix.policy, "bad_episodes": n_bad,
               "expert_return_mean": float(np.mean(rec["episode_returns"])),
               "bad_return_mean": float(np.mean(bad["episode_returns"]))}  # fmt: skip
        if cfg.mix.policy == "noise":
            mix["noise_std"] = float(cfg.mix.noise_std)
        mix.update(bad_info)
        rec, mix["bad_episode_ids"] = mix_episodes(rec, bad, np.random.default_rng(cfg.seed))
    returns = rec.pop("episode_returns")
    ds = demos.from_arrays(
        **rec,
        env=name,
        seed=cfg.seed,
        episode_returns=returns,
        expert={
            "algo": algo,
            "train_steps": steps,
            "checkpoint": str(expert_dir),
            "train_seconds": round(train_s, 1),
            **({"scripted": script_kw} if algo == "scripted" else {}),
            **({"mix": mix} if mix else {}),
        },
    )
    demos.save(ds, out)
    s = demos.summary(ds)
    print(
        json.dumps(
            {k: s[k] for k in s if k not in ("action_min", "action_max")}, indent=2, default=str
        )
    )
    mean = float(ds.meta["return_mean"])
    expert_mean = mix.get("expert_return_mean", mean)  # a mix is judged by its expert episodes
    floor = cfg.expert.min_return if cfg.expert.min_return is not None else MIN_RETURN.get(name)
    if floor is not None and expert_mean < floor:
        warnings.warn(
            f"expert mean return {expert_mean:.1f} is below {floor:g} for {name}: the demos "
            "may be weak (train longer: expert.total_steps=...)",
            stacklevel=1,
        )
        print(f"WARNING: expert mean return {expert_mean:.1f} < {floor:g} (weak expert)",
              file=sys.stderr)  # fmt: skip
    bad = (f"; {mix['bad_episodes']} from the {mix['policy']} policy, return "
           f"{mix['bad_return_mean']:.1f}, expert's {expert_mean:.1f}") if mix else ""
    print(
        f"demos: {out.absolute()} ({ds.num_frames} frames, {cfg.episodes} episodes, "
        f"return {mean:.1f} ± {float(ds.meta['return_std']):.1f}{bad}; recorded in "
        f"{time.perf_counter() - t1:.0f}s, expert trained in {train_s:.0f}s)"
    )
    return out


MIX_POLICIES = ("noise", "random", "checkpoint")


def _check_mix(mix) -> None:
    if not (isinstance(mix.share, (int, float)) and 0.0 <= mix.share < 1.0):
        raise UserError(f"mix.share must be in [0, 1), got {mix.share!r}")
    if mix.policy not in MIX_POLICIES:
        raise UserError(f"mix.policy must be one of {', '.join(MIX_POLICIES)}, got {mix.policy!r}")
    if not (isinstance(mix.noise_std, (int, float)) and mix.noise_std > 0):
        raise UserError(f"mix.noise_std must be > 0, got {mix.noise_std!r}")
    step = mix.checkpoint_step
    if mix.policy != "checkpoint":
        if mix.checkpoint is not None or step is not None:
            raise UserError(f"mix.checkpoint and mix.checkpoint_step are for "
                            f"mix.policy=checkpoint, got mix.policy={mix.policy}")  # fmt: skip
        return
    if not mix.checkpoint:
        raise UserError("mix.policy=checkpoint needs mix.checkpoint=<a run directory or an "
                        "exported policy of this env>")  # fmt: skip
    if not Path(mix.checkpoint).exists():
        raise UserError(f"mix.checkpoint={mix.checkpoint} does not exist")
    if step is not None and (isinstance(step, bool) or not isinstance(step, int) or step < 0):
        raise UserError(f"mix.checkpoint_step must be a checkpoint's epoch (an int >= 0) or null, "
                        f"got {step!r}")  # fmt: skip


def _bad_policy(mix, expert, action_size: int, env_name: str):
    """(policy, header fields) of the bad episodes: the expert's action plus N(0, noise_std^2)
    noise, uniform actions (the recorder clips to [-1, 1]), or another trained policy of this env
    (deterministic, e.g. an early checkpoint)."""
    import jax

    if mix.policy == "random":
        return (lambda obs, key: jax.random.uniform(key, (obs.shape[0], action_size), minval=-1.0,
                                                    maxval=1.0)), {}  # fmt: skip
    if mix.policy == "checkpoint":
        from demoppo_jax import checkpoint as ckpt

        try:
            fn, trainer, info = ckpt.load_policy(mix.checkpoint, step=mix.checkpoint_step)
        except ckpt.CheckpointError as e:
            raise UserError(f"mix.checkpoint={mix.checkpoint}: {e}") from None
        if trainer.config.env != env_name:
            raise UserError(f"mix.checkpoint={mix.checkpoint} is a {trainer.config.env!r} policy, "
                            f"not {env_name!r}")  # fmt: skip
        return (lambda obs, key: fn(obs)), {"checkpoint": str(mix.checkpoint),
                                            "checkpoint_train_steps": int(info["train_steps"])}

    def noisy(obs, key):
        k_exp, k_noise = jax.random.split(key)
        a = expert(obs, k_exp)
        return a + mix.noise_std * jax.random.normal(k_noise, a.shape)

    return noisy, {}


def mix_episodes(good: dict, bad: dict, rng: np.random.Generator) -> tuple[dict, list[int]]:
    """Two recordings' episodes in one random order (so the held-out last frames mix both),
    episode ids renumbered; ``episode_returns`` follows the order. Also returns the new ids
    of ``bad``'s episodes."""
    eps = [(rec, e) for rec in (good, bad) for e in range(len(rec["episode_returns"]))]
    order = rng.permutation(len(eps))
    parts = {k: [] for k in good if k != "episode_returns"}
    returns = []
    for new_id, i in enumerate(order):
        rec, e = eps[i]
        sel = rec["episode_id"] == e
        for k in parts:
            parts[k].append(np.full(sel.sum(), new_id, rec[k].dtype) if k == "episode_id"
                            else rec[k][sel])  # fmt: skip
        returns.append(rec["episode_returns"][e])
    out = {k: np.concatenate(v) for k, v in parts.items()}
    out["episode_returns"] = np.asarray(returns)
    return out, sorted(int(n) for n, i in enumerate(order) if eps[i][0] is bad)


def shipped_expert(env_name: str, root: str | os.PathLike = "demos") -> Path | None:
    """The expert policy that ships for ``env_name`` (``demos/<env>/expert_ppo/policy``), if any."""
    p = Path(root) / env_name / "expert_ppo" / "policy"
    return p if p.is_dir() else None


def record_from_shipped(env_name: str, out: Path, episodes: int = 100) -> Path:
    """Records ``episodes`` episodes (the paper's 100) of the shipped expert into ``out``:
    ``make_demos env=<env> expert.checkpoint=demos/<env>/expert_ppo/policy out=<out>``."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    expert = shipped_expert(env_name)
    if expert is None:
        raise UserError(f"no shipped expert for {env_name!r} (demos/{env_name}/expert_ppo/policy)")
    schema.register()
    overrides = [f"env={env_name}", f"expert.checkpoint={expert}", f"episodes={episodes}",
                 f"out={out}"]  # fmt: skip
    if GlobalHydra.instance().is_initialized():  # inside experiments.run (same config dir)
        return make_demos(compose("make_demos", overrides=overrides))
    conf = str((Path(__file__).parent / "conf").absolute())
    with initialize_config_dir(config_dir=conf, version_base="1.3"):
        return make_demos(compose("make_demos", overrides=overrides))


def main(argv: list[str] | None = None) -> None:
    schema.register()
    run_compose_app("make_demos", make_demos, argv)


if __name__ == "__main__":
    exit_after(main)

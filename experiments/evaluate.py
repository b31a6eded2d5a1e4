"""Evaluate a trained policy: mean ± std return of deterministic episodes, optional video.

python -m experiments.evaluate checkpoint=runs/hopper/20261212-101010 episodes=10 render=true
"""

from __future__ import annotations

import json
from pathlib import Path

from demoppo_jax.experiments.common import UserError, exit_after, run_compose_app, set_precision


def _mj_model(env):
    inner = getattr(env, "unwrapped", env)
    for obj in (inner, getattr(inner, "sys", None)):
        if obj is not None and getattr(obj, "mj_model", None) is not None:
            return obj.mj_model
    raise UserError(f"env {getattr(inner, 'env_name', inner)} has no MuJoCo model to render")


def render_episode(env, policy, key, steps: int, path: Path, width: int, height: int, camera=None):
    """Rolls one episode (no jit of the whole loop: steps are jitted) and writes a video."""
    import mediapy
    import mujoco

    from demoppo_jax.envs import rendering
    from demoppo_jax.envs.wrappers import env_jit

    reset, step = env_jit(env, env.reset), env_jit(env, env.step)
    state = reset(key)
    # Envs that randomise the model per episode (jaka's button) provide the episode's model.
    model = env.mj_model_for(state) if hasattr(env, "mj_model_for") else _mj_model(env)
    data = mujoco.MjData(model)
    ok, why = rendering.available()
    if not ok:
        raise UserError(f"cannot render: {why}")
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as e:  # no OpenGL context (set MUJOCO_GL=egl or osmesa)
        raise UserError(
            f"cannot create a MuJoCo renderer ({e}); try MUJOCO_GL=egl or osmesa"
        ) from None
    if camera is None and model.ncam > 0:
        camera = 0

    def datas():
        nonlocal state
        for _ in range(steps):
            yield rendering.from_mjx(model, state.pipeline_state, data)
            state = step(state, policy(state.obs[None])[0])
            if float(state.done) > 0:
                break

    with renderer:
        frames = rendering.frames(renderer, datas(), camera if camera is not None else -1)
    fps = round(1.0 / float(getattr(env, "dt", 0.02)))
    import imageio_ffmpeg  # ships an ffmpeg binary: no system ffmpeg needed

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    mediapy.write_video(str(path), frames, fps=fps)
    return path


def evaluate(cfg) -> dict:
    import jax
    import numpy as np

    from demoppo_jax import checkpoint as ckpt
    from demoppo_jax.acting import evaluate as eval_fn
    from demoppo_jax.envs.wrappers import env_jit

    set_precision("highest")
    run_dir = Path(cfg.checkpoint)
    if not ((run_dir / ckpt.CHECKPOINT_DIR).is_dir() or ckpt.is_exported_policy(run_dir)):
        raise UserError(
            f"checkpoint={run_dir}: neither a run directory (no {ckpt.CHECKPOINT_DIR}/ there) "
            f"nor an exported policy (no {ckpt.POLICY_META})"
        )
    if cfg.episodes < 1:
        raise UserError(f"episodes must be >= 1, got {cfg.episodes}")
    if cfg.render:  # before the evaluation, not after it (minutes on a CPU)
        from demoppo_jax.envs import rendering

        ok, why = rendering.available()
        if not ok:
            raise UserError(f"cannot render: {why}")
    try:
        trainer, pp, norm, _ = ckpt.load_policy_params(run_dir, run=cfg.run)
    except ckpt.CheckpointError as e:
        raise UserError(str(e)) from None
    policy = ckpt.policy_fn(trainer, pp, norm)
    env = trainer.env
    fn = env_jit(
        env, lambda k: eval_fn(env, trainer.networks, pp, norm, k, cfg.episodes, env.episode_length)
    )
    m = jax.device_get(fn(jax.random.PRNGKey(cfg.seed)))
    out = {k: float(np.asarray(v)) for k, v in m.items()}
    out.update(checkpoint=str(run_dir), run=cfg.run, episodes=cfg.episodes, env=trainer.config.env)
    print(json.dumps(out, indent=2))
    print(f"return: {out['eval/episode_reward']:.2f} ± {out['eval/episode_reward_std']:.2f} "
          f"over {cfg.episodes} episodes")  # fmt: skip
    if cfg.render:
        path = Path(cfg.video) if cfg.video else run_dir / "episode.mp4"
        render_episode(env.unwrapped, policy, jax.random.PRNGKey(cfg.seed), cfg.render_steps, path,
                       cfg.width, cfg.height, cfg.camera)  # fmt: skip
        print(f"video: {path.absolute()}")
        out["video"] = str(path)
    return out


def main(argv: list[str] | None = None) -> None:
    run_compose_app("evaluate", evaluate, argv)


if __name__ == "__main__":
    exit_after(main)

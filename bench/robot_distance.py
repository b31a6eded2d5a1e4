"""Task statistics of a trained robot policy (deterministic, 8 episodes, randomised targets).

inmoov: fingertip-tomato distance after the first step vs at the end (and within 0.1 m);
jaka: tool-button distance, fraction of episodes that pressed the button, obstacle contacts, the
closest arm-link clearance, and the press rate split by whether the obstacle starts out moving
towards the button. Both: the episode return under the env's reward.

python bench/robot_distance.py <run dir, exported policy dir or scripted:ENV> [episodes]
    [--per-episode] [--steps=T] [--seed=S] [--scripted=KEY=VALUE,...] [--runs=all|R,R,...]

``--steps=T``: roll T steps per episode instead of the training episode length (the env has no
terminal state, so a longer roll is the same task with more time).

``--per-episode`` (jaka): one line per episode, sorted by button x: pressed, closest distance,
final button - tool, closest obstacle distance, joint targets at their limits, final joints.

``--seed=S``: the episodes' PRNG seed (default 7).

``--runs=all`` (or a comma list of run indices): every run of a multi-run directory (seeds x
settings), each with the same episodes and one compile, then one line per run (its seed and LfD
ratio) with the task figures; default: run 0 only.

``scripted:jaka``: the env's scripted expert (``make_demos expert.algo=scripted``) at the env's
default episode length; ``--scripted=safe_y=0.05,retreat_ahead=0.45`` sets its arguments.
"""

import sys

import jax
import numpy as np

from demoppo_jax import checkpoint as ckpt
from demoppo_jax.envs.wrappers import env_jit

args = [a for a in sys.argv[1:] if not a.startswith("--")]
flags = dict((a.split("=", 1) + [""])[:2] for a in sys.argv[1:] if a.startswith("--"))
usage = f"usage: {' '.join(__doc__.split(chr(10) * 2)[2].split())} (got {sys.argv[1:]})"
known = {"--per-episode", "--steps", "--seed", "--scripted", "--runs"}
if not args or set(flags) - known or len(args) > 2:
    sys.exit(usage)
try:
    N = int(args[1]) if len(args) > 1 else 8
    T = int(flags["--steps"]) if "--steps" in flags else None
    seed = int(flags.get("--seed", 7))
    kw = dict(kv.split("=") for kv in flags.get("--scripted", "").split(",") if kv)
    kw = {k: float(v) for k, v in kw.items()}
except ValueError:
    sys.exit(usage)
if N < 1 or (T is not None and T < 1):
    sys.exit(f"episodes and --steps must be >= 1; {usage}")
per_episode = "--per-episode" in flags
if args[0].startswith("scripted:"):
    from demoppo_jax import envs

    name = args[0].split(":", 1)[1]
    if name not in envs.names() or envs.spec(name).scripted_expert is None:
        sys.exit(f"robot_distance: no scripted expert for {name!r}")
    env = envs.make(name)
    scripted = envs.spec(name).scripted_expert(env, **kw)  # a bad key: TypeError naming it
    T = T or env.episode_length

    def policy(obs, params):
        return scripted(obs)

    params = [None]
    run_ids = [0]
else:
    trainer, pp, norm, info = ckpt.load_policy_params(args[0])
    env = trainer.env.unwrapped
    T = T or trainer.env.episode_length
    name = trainer.config.env
    saved = None if ckpt.is_exported_policy(args[0]) else ckpt.read_config(args[0])
    n_runs = 1 if saved is None else saved.num_runs
    sel = flags.get("--runs", "0")
    try:
        run_ids = list(range(n_runs)) if sel == "all" else [int(r) for r in sel.split(",")]
    except ValueError:
        sys.exit(f"--runs={sel}: 'all' or a comma list of run indices; {usage}")
    if any(not 0 <= r < n_runs for r in run_ids):
        sys.exit(f"--runs={sel}: {args[0]} holds {n_runs} run(s) (indices 0-{n_runs - 1})")
    if saved is None:
        params = [(pp, norm)]
    else:  # every run's networks from the one restored batched state
        batched = (info["state"].policy_params, info["state"].normalizer)
        params = [jax.tree.map(lambda x, r=r: x[r], batched) for r in run_ids]

    def policy(obs, params):
        return trainer.networks.deterministic(params[0], params[1], obs)


KEYS = {
    "inmoov": ("reward_distance",),
    "jaka": ("dist", "pressed", "contacts", "obstacle_dist", "clearance"),
}
if name not in KEYS:
    sys.exit(f"robot_distance: env {name!r} is not a robot; valid: {', '.join(KEYS)}")


@env_jit(env)
def roll(key, params):
    s0 = jax.vmap(env.reset)(jax.random.split(key, N))

    def f(s, _):
        s = jax.vmap(env.step)(s, policy(s.obs, params))
        return s, {"reward": s.reward, **{k: s.metrics[k] for k in KEYS[name]}}

    s, m = jax.lax.scan(f, s0, None, length=T)
    return m, s0, s


def summarise(m, first):
    """Prints the task figures of one policy's episodes; returns the headline ones."""
    ds = np.asarray(-m["reward_distance"] if name == "inmoov" else m["dist"])
    what = "fingertip-tomato" if name == "inmoov" else "tool-button"
    ret = np.asarray(m["reward"]).sum(0)
    print(f"{name}: {N} episodes of {T} steps; episode return {ret.mean():.1f} ± {ret.std():.1f}")
    print(f"{what} distance after step 1: {ds[0].mean():.3f} ± {ds[0].std():.3f} m")
    print(f"{what} distance at the end:   {ds[-1].mean():.3f} ± {ds[-1].std():.3f} m")
    print(f"closest in episode: {ds.min(0).mean():.3f} m; within 0.1 m / 0.05 m at the end: "
          f"{(ds[-1] < 0.1).mean():.0%} / {(ds[-1] < 0.05).mean():.0%}")  # fmt: skip
    out = {"return": ret.mean(), "end": ds[-1].mean(), "within_0.05": (ds[-1] < 0.05).mean(),
           "within_0.1": (ds[-1] < 0.1).mean()}  # fmt: skip
    if name == "jaka":
        pressed, contacts = np.asarray(m["pressed"]), np.asarray(m["contacts"])
        print(f"button pressed at some step: {(pressed.max(0) > 0).mean():.0%} of episodes; "
              f"pressed at the end: {(pressed[-1] > 0).mean():.0%}; steps pressed: "
              f"{pressed.mean():.0%}")  # fmt: skip
        touched = contacts.max(0) > 0
        print(f"arm-obstacle contacts: {touched.mean():.0%} ({touched.sum()} of {touched.size}) "
              "of episodes touched; "
              f"{contacts.sum(0).mean():.1f} contact-steps per episode")  # fmt: skip
        clear = np.asarray(m["clearance"]).min(0)  # closest any arm link came to the obstacle
        print(f"closest arm-link clearance in episode: {clear.mean():.3f} ± {clear.std():.3f} m "
              f"(median {np.median(clear):.3f} m)")  # fmt: skip
        # does the obstacle start out moving towards the button (it then sweeps across it)?
        button_x = np.asarray(first.info["button_pos"])[:, 0]
        obstacle_x = np.asarray(first.pipeline_state.mocap_pos)[:, env._obst_mocap, 0]
        toward = np.sign(button_x - obstacle_x) == np.asarray(first.info["obstacle_dir"])
        hit = pressed.max(0) > 0
        for label, sel in (("towards", toward), ("away from", ~toward)):
            rate = f"{hit[sel].mean():.0%}" if sel.any() else "-"
            print(f"obstacle moving {label} the button: {sel.sum()} episodes, pressed in {rate}")
        out.update(pressed=(pressed.max(0) > 0).mean(), touched=touched.mean())
        return out | {"toward": toward, "obstacle_x": obstacle_x, "hit": hit}
    return out


rows = []
for r, prm in zip(run_ids, params, strict=True):
    m, first, last = jax.device_get(roll(jax.random.PRNGKey(seed), prm))  # metrics [T, N]
    if len(run_ids) > 1:
        print(f"--- run {r}")
    rows.append(summarise(m, first))
if len(run_ids) > 1:
    # labels from the saved config (the loaded trainer's has every LfD ratio set to 0)
    print(f"--- {len(run_ids)} runs, the same {N} episodes each (seed {seed})")
    for r, row in zip(run_ids, rows, strict=True):
        values = " ".join(f"{k}={v}" for k, v in saved.run_values(r).items())
        figs = " ".join(f"{k}={v:.3f}" for k, v in row.items() if np.ndim(v) == 0)
        print(f"run {r} seed {saved.run_seed(r)} {values}: {figs}")
if name == "jaka":
    toward, obstacle_x, hit = rows[-1]["toward"], rows[-1]["obstacle_x"], rows[-1]["hit"]
    ds = np.asarray(m["dist"])

if name == "jaka" and per_episode:
    button = np.asarray(last.info["button_pos"])
    data = last.pipeline_state
    sites = np.asarray(data.site_xpos)
    rel = sites[:, env._button_site] - sites[:, env._tool_site]  # button top - tool tip
    ctrl, q = np.asarray(data.ctrl), np.asarray(data.qpos)[:, env._arm_qadr]
    lo, hi = np.asarray(env._ctrl_lo), np.asarray(env._ctrl_hi)
    for i in np.argsort(button[:, 0]):
        at_limit = np.where((ctrl[i] <= lo + 1e-3) | (ctrl[i] >= hi - 1e-3))[0].tolist()
        print(f"button ({button[i, 0]:+.2f}, {button[i, 1]:+.2f}) pressed={int(hit[i])} "
              f"obstacle x0={obstacle_x[i]:+.2f} {'towards' if toward[i] else 'away'} "
              f"closest={ds[:, i].min():.3f} end button-tool=({rel[i, 0]:+.3f}, {rel[i, 1]:+.3f}, "
              f"{rel[i, 2]:+.3f}) obstacle closest={m['obstacle_dist'][:, i].min():.2f} "
              f"targets at limits={at_limit} q={np.round(q[i], 2).tolist()}")  # fmt: skip

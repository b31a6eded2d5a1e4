"""A fresh start's time to its first finished epoch and first evaluation, caches off.

Each sample is a new process (nothing cached in memory; ``compilation_cache_dir`` off) that
builds the trainer as the CLI does (`paper` preset by default, ``--seeds`` x ``--lfd-sweep``
runs, the shipped demonstrations) and times, through the public API only: ``make_train``,
``init_runs`` (trace, compile and run), the first chunk call (one epoch: trace, compile, run),
the first ``evaluate`` and a second epoch. ``--checkout DIR`` times another checkout of the
project the same way (e.g. ``git worktree add /tmp/ref <commit>``); samples of every checkout
alternate, so that a machine's slow minutes hit them alike. Medians, and every sample in
``--json``.

    python bench/first_start.py --env hopper --seeds 5 --lfd-sweep 0,0.2 --repeats 3 \\
        --checkout /tmp/ref --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def sample(
    env: str,
    seeds: int,
    sweep: list[float],
    demos: str | None,
    num_eval_envs: int,
    overrides: tuple = (),
):
    """One start in this process: seconds per stage."""
    t_start = time.perf_counter()
    import jax

    from demoppo_jax.config import LfDConfig, TrainConfig
    from demoppo_jax.experiments.common import load_demo_frames
    from demoppo_jax.train import make_env, make_train

    jax.config.update("jax_default_matmul_precision", "highest")  # as the CLI
    jax.config.update("jax_enable_compilation_cache", False)
    lfd = LfDConfig(demos=demos) if demos else LfDConfig()
    cfg = TrainConfig(env=env, seeds=seeds, lfd_sweep=tuple(sweep), epochs_per_chunk=1,
                      total_steps=1, num_eval_envs=num_eval_envs, lfd=lfd,
                      env_overrides=overrides)  # fmt: skip
    out, t = {}, time.perf_counter()

    def lap(name):
        nonlocal t
        now = time.perf_counter()
        out[name], t = now - t, now

    env = make_env(cfg)  # one env, as the CLI builds it
    trainer = make_train(cfg, demos=load_demo_frames(cfg, env), env=env)
    lap("make_train")
    state = jax.block_until_ready(trainer.init_runs(trainer.run_keys(), trainer.run_ratios()))
    lap("init")
    state, _ = jax.block_until_ready(trainer.chunk(state, trainer.demos))
    lap("first epoch")
    out["to first epoch"] = t - t_start
    if num_eval_envs:
        jax.block_until_ready(trainer.evaluate(state, jax.random.PRNGKey(0)))
        lap("first eval")
        out["to first eval"] = t - t_start
    jax.block_until_ready(trainer.chunk(state, trainer.demos))
    lap("second epoch")
    out["runs"] = cfg.num_runs
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="hopper")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--lfd-sweep", default="0,0.2", help="comma list of lfd.ratio values")
    p.add_argument("--demos", default=None, help="default: demos/<env>/expert.npz")
    p.add_argument("--num-eval-envs", type=int, default=4, help="as the CLI's default (0: off)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--checkout", action="append", default=[], help="another checkout to time")
    p.add_argument(
        "--env-override",
        action="append",
        default=[],
        metavar="KEY=INT",
        help="envs.make override, e.g. solver_iterations=1 (repeatable)",
    )
    p.add_argument("--json", default=None)
    p.add_argument("--sample", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    sweep = [float(x) for x in a.lfd_sweep.split(",")] if a.lfd_sweep else []
    demos = a.demos or (f"demos/{a.env}/expert.npz" if any(sweep) else None)
    overrides = []
    for kv in a.env_override:
        k, _, v = kv.partition("=")
        if not k or not v.lstrip("-").isdigit():
            raise SystemExit(f"--env-override {kv!r}: expected KEY=INT, e.g. solver_iterations=1")
        overrides.append((k, int(v)))
    if a.sample:
        print(json.dumps(sample(a.env, a.seeds, sweep, demos, a.num_eval_envs, tuple(overrides))))
        return
    if demos and not Path(demos).exists():
        raise SystemExit(f"{demos} does not exist (make it with python -m experiments.make_demos)")
    checkouts = [HERE, *(Path(c).resolve() for c in a.checkout)]
    args = [sys.executable, str(Path(__file__).resolve()), "--sample", "--env", a.env,
            "--seeds", str(a.seeds), "--lfd-sweep", a.lfd_sweep, "--num-eval-envs",
            str(a.num_eval_envs), *(f"--env-override={kv}" for kv in a.env_override)]  # fmt: skip
    args += ["--demos", str(Path(demos).resolve())] if demos else []
    rows = {str(c): [] for c in checkouts}
    for _ in range(a.repeats):
        for c in checkouts:
            # the checkout first; the rest kept (on the device: the prelude's wheels)
            path = [str(c), *filter(None, os.environ.get("PYTHONPATH", "").split(os.pathsep))]
            env = {**os.environ, "PYTHONPATH": os.pathsep.join(path)}
            r = subprocess.run(args, cwd=c, env=env, capture_output=True, text=True, check=False)
            if r.returncode:
                raise SystemExit(f"a sample in {c} failed:\n{r.stderr[-3000:]}")
            rows[str(c)].append(json.loads(r.stdout.strip().splitlines()[-1]))
    import jax

    dev = jax.devices()[0].device_kind
    print(
        f"{a.env}, {rows[str(HERE)][0]['runs']} runs; device {dev}, {os.cpu_count()} host "
        f"cores; median of {a.repeats} fresh processes, caches off"
    )
    keys = [k for k in rows[str(HERE)][0] if k != "runs"]
    head = ["checkout (commit)", *keys]
    body = []
    for c, samples in rows.items():
        commit = subprocess.run(["git", "-C", c, "rev-parse", "--short", "HEAD"],
                                capture_output=True, text=True).stdout.strip()  # fmt: skip
        dirty = subprocess.run(["git", "-C", c, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()  # fmt: skip
        name = f"{c} ({commit}{'+changes' if dirty else ''})"
        body.append([name] + [f"{statistics.median(s[k] for s in samples):.1f}" for k in keys])
        for s in samples:
            s.update(checkout=c, commit=commit, changes=bool(dirty))
    sys.path.insert(0, str(HERE / "bench"))
    from throughput import render_table

    print(render_table(head, body, left=lambda i: i == 0))
    if a.json:
        Path(a.json).write_text(json.dumps([s for v in rows.values() for s in v], indent=1))


if __name__ == "__main__":
    main()

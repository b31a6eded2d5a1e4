"""Paper-preset epoch time (4 envs x 1000 steps per run, 40 full-batch passes) for R vmapped runs.

At the ``paper`` preset a run's wall-clock is one env step's latency x 1000 per epoch, whatever
the device; this script times exactly that, for the settings that change it: the MJX solver
budget (``--env-override solver_iterations=1 --env-override ls_iterations=4``), the number of
runs in one program (``--runs 1,10,50``) and, set from the shell, ``XLA_FLAGS`` or
``JAX_PLATFORMS=cpu``. One row per ``--runs`` value: AOT compile, the first call, then the median
of ``--repeats`` one-epoch calls; steps/s per run and in total.

    python bench/paper_speed.py --env hopper --runs 1,5 --repeats 2          # CPU, ~2 min
    python bench/paper_speed.py --env hopper --runs 10 --env-override ls_iterations=4 \\
        --label "ls 4" --json out.json                  # appends its rows to out.json
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

import jax

sys.path.insert(0, str(Path(__file__).parent))
import throughput as tp  # noqa: E402


def time_runs(env_name: str, runs: int, env_overrides: dict, repeats: int) -> dict:
    """``throughput.prepare_ours``'s timing of one-epoch chunks, as per-run and total rates."""
    env, note = tp.resolve_env(env_name, env_overrides)
    if env is None:
        raise SystemExit(note)
    shape = dataclasses.replace(tp.preset_shape("paper", env_name), chunk_epochs=1)
    cfg = tp.make_config(env_name, shape, int(env.episode_length), seeds=runs,
                         env_overrides=env_overrides)  # fmt: skip
    job, _ = tp.prepare_ours(cfg)
    tp.run_interleaved([job], repeats)
    if job.error:
        raise SystemExit(job.error)
    row = job.finish(job.times)
    per_run = cfg.steps_per_epoch / row["epoch_s"]
    return {"env": env_name, "runs": runs, "env_overrides": env_overrides,
            "lower_s": row["lower_s"], "compile_s": row["xla_compile_s"],
            "first_call_s": row["first_call_s"], "epoch_s": row["epoch_s"],
            "epoch_times": row["chunk_s_all"],
            "ms_per_env_step": 1e3 * row["epoch_s"] / shape.unroll_length,
            "steps_per_s_per_run": per_run, "steps_per_s_total": per_run * runs}  # fmt: skip


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="hopper")
    p.add_argument("--runs", default="1,10", help="vmapped runs per program, comma list")
    p.add_argument("--repeats", type=int, default=2, help="timed one-epoch calls (median)")
    p.add_argument("--env-override", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--label", default="", help="names this variant in the table")
    p.add_argument("--json", default=None, help="append the rows to this JSON list")
    a = p.parse_args(argv)
    overrides = tp._env_overrides(p, a.env_override)
    jax.config.update("jax_default_matmul_precision", "highest")  # as the CLI
    dev = jax.devices()[0]
    where = f"{dev.platform} ({dev.device_kind}, {os.cpu_count()} host cores)"
    label = a.label or ",".join(f"{k}={v}" for k, v in overrides.items()) or "default"
    rows = []
    for r in tp._split_list([a.runs], int):
        row = time_runs(a.env, r, overrides, a.repeats)
        row.update(label=label, device=where, xla_flags=os.environ.get("XLA_FLAGS", ""),
                   jax=jax.__version__)  # fmt: skip
        rows.append(row)
        if a.json:  # after every row, so a process cut by a time limit keeps what it measured
            tp.append_json(a.json, [row])
    head = ["env", "variant", "runs", "compile s", "epoch s", "ms/step", "steps/s/run", "total"]
    body = [[x["env"], x["label"], str(x["runs"]), f"{x['compile_s']:.1f}", f"{x['epoch_s']:.2f}",
             f"{x['ms_per_env_step']:.2f}", f"{x['steps_per_s_per_run']:,.0f}",
             f"{x['steps_per_s_total']:,.0f}"] for x in rows]  # fmt: skip
    print(f"device: {where}; jax {jax.__version__}; XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}")
    print(tp.render_table(head, body, left=lambda i: i < 2))
    return rows


if __name__ == "__main__":
    main()

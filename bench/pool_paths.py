"""A chunk's two reset-pool paths in one process: epoch time with the epochs' pools from the
shared reset program (``Trainer.chunk_pools``, the default while they fit ``programs.POOL_BYTES``)
against the pools refreshed inside the chunk program (``POOL_BYTES = -1``).

Both programs are compiled in the same process and called in alternation (ABBA), so that a
machine's slow minutes hit them alike; the first call of each (its compile) is printed apart.

    python bench/pool_paths.py --env hopper --runs 10 --repeats 8 --json out.json   # CPU, ~3 min
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import time
from pathlib import Path

import jax

sys.path.insert(0, str(Path(__file__).parent))
import throughput as tp  # noqa: E402


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="hopper")
    p.add_argument("--runs", type=int, default=10, help="vmapped runs (paper preset)")
    p.add_argument("--repeats", type=int, default=8, help="timed one-epoch calls per path")
    p.add_argument("--json", default=None, help="append the result to this JSON list")
    a = p.parse_args(argv)
    from demoppo_jax import programs, train

    jax.config.update("jax_default_matmul_precision", "highest")  # as the CLI
    env, note = tp.resolve_env(a.env, {})
    if env is None:
        raise SystemExit(note)
    shape = dataclasses.replace(tp.preset_shape("paper", a.env), chunk_epochs=1)
    cfg = tp.make_config(a.env, shape, int(env.episode_length), seeds=a.runs)
    trainer = train.make_train(cfg)
    state = jax.block_until_ready(trainer.init_runs(trainer.run_keys(), trainer.run_ratios()))
    paths = {"outside": programs.POOL_BYTES, "inside": -1}
    first, times = {}, {k: [] for k in paths}

    def call(name):
        nonlocal state
        programs.POOL_BYTES = paths[name]
        t0 = time.perf_counter()
        state = jax.block_until_ready(trainer.chunk(state, trainer.demos)[0])
        return time.perf_counter() - t0

    try:
        for name in paths:
            first[name] = call(name)  # trace, compile, run
            call(name)  # warm-up
        order = list(paths)
        for r in range(a.repeats):
            for name in order if r % 2 == 0 else order[::-1]:
                times[name].append(call(name))
        t0 = time.perf_counter()
        jax.block_until_ready(trainer.chunk_pools(state))
        pools_ms = 1e3 * (time.perf_counter() - t0)
    finally:
        programs.POOL_BYTES = paths["outside"]
    dev = jax.devices()[0]
    out = {"env": a.env, "runs": a.runs, "repeats": a.repeats, "jax": jax.__version__,
           "device": f"{dev.platform} ({dev.device_kind}, {os.cpu_count()} host cores)",
           "first_call_s": first, "epoch_s": times, "chunk_pools_ms": pools_ms,
           "median_s": {k: statistics.median(v) for k, v in times.items()}}  # fmt: skip
    print(f"{a.env}, {a.runs} runs, {out['device']}; jax {jax.__version__}")
    print(tp.render_table(
        ["pools", "first call s", "epoch s (median)", "min", "max"],
        [[k, f"{first[k]:.1f}", f"{out['median_s'][k]:.2f}", f"{min(v):.2f}", f"{max(v):.2f}"]
         for k, v in times.items()], left=lambda i: i < 1))  # fmt: skip
    print(f"chunk_pools (the reset program's calls for one chunk): {pools_ms:.1f} ms")
    if a.json:
        tp.append_json(a.json, [out])
    return out


if __name__ == "__main__":
    main()

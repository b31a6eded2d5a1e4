"""Where the XLA compile of a paper-preset chunk goes: the compile traced by ``jax.profiler``
and its host events summed by name (HLO passes, the fusion emitter's kernels, LLVM codegen,
thunk emission), with the number of fused kernels.

The chunk is the trainer's one-epoch program for ``--runs`` vmapped runs, lowered first (its
trace and lowering are timed apart) and compiled once under the profiler, caches off.

    python bench/compile_passes.py --env hopper --runs 10 --json out.json    # CPU, ~1 min
    python bench/compile_passes.py --env hopper --runs 10 --lfd-ratio 0.2 --trace-profile 30

``--trace-profile N`` also runs the trace and lowering under ``cProfile`` (which slows them about
1.5x: read the shares) and lists its N functions of most cumulative time.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import gzip
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import jax

# bench/profile.py would shadow the stdlib's profile, which cProfile imports
_BENCH = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _BENCH]
import cProfile  # noqa: E402
import pstats  # noqa: E402

sys.path.insert(0, str(_BENCH))
import throughput as tp  # noqa: E402

# the events that partition the compile (nested ones are listed too; shares do not add up)
KEY_EVENTS = (
    "PjRtCpuClient::Compile",
    "CpuCompiler::RunBackend",
    "FusionCompiler::Compile",
    "Codegen",
    "ThunkEmitter::EmitEntryComputation",
    "ThunkEmitter::ConsumeKernels",
)


def host_events(trace: dict) -> dict[str, tuple[int, float]]:
    """{event name: (count, seconds summed)} of a Perfetto trace's complete events."""
    agg = collections.defaultdict(lambda: [0, 0.0])
    for e in trace["traceEvents"]:
        if e.get("ph") == "X":
            a = agg[e["name"]]
            a[0] += 1
            a[1] += e.get("dur", 0) / 1e6
    return {k: (int(n), float(s)) for k, (n, s) in agg.items()}


def trace_profile(program, args, top: int) -> list[tuple[str, int, float]]:
    """The trace + lowering again under cProfile (the program's trace cache cleared first):
    [(``file:line(function)``, calls, cumulative s)] of its ``top`` functions."""
    jax.clear_caches()
    prof = cProfile.Profile()
    prof.enable()
    program.lower(*args)
    prof.disable()
    stats = pstats.Stats(prof).stats  # {(file, line, fn): (cc, nc, tt, ct, callers)}
    rows = sorted(stats.items(), key=lambda kv: -kv[1][3])[:top]
    return [(f"{Path(f).name}:{ln}({fn})", nc, ct) for (f, ln, fn), (_, nc, _, ct, _) in rows]


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="hopper")
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--top", type=int, default=25, help="events listed")
    p.add_argument(
        "--lfd-ratio",
        type=float,
        default=0.0,
        help="every run's demonstration ratio (> 0: the LfD chunk, synthetic demos)",
    )
    p.add_argument("--demo-frames", type=int, default=100_000, help="synthetic demo frames")
    p.add_argument("--json", default=None, help="append the result to this JSON list")
    p.add_argument(
        "--trace-profile",
        type=int,
        default=0,
        metavar="N",
        help="cProfile the trace + lowering; list its N top functions (cumulative)",
    )
    a = p.parse_args(argv)
    if a.trace_profile < 0:
        p.error(f"--trace-profile must be >= 0 (functions listed), got {a.trace_profile}")
    from demoppo_jax.train import make_train

    jax.config.update("jax_default_matmul_precision", "highest")  # as the CLI
    jax.config.update("jax_enable_compilation_cache", False)
    env, note = tp.resolve_env(a.env, {})
    if env is None:
        raise SystemExit(note)
    shape = dataclasses.replace(tp.preset_shape("paper", a.env), chunk_epochs=1)
    cfg = tp.make_config(a.env, shape, int(env.episode_length), seeds=a.runs, ratio=a.lfd_ratio)
    demos = None
    if a.lfd_ratio > 0:
        from demoppo_jax.envs.wrappers import traced_observation_size  # no un-jitted reset

        obs = traced_observation_size(env.reset)
        demos = tp.synthetic_demos(obs, env.action_size, a.demo_frames)
    trainer = make_train(cfg, demos=demos)
    state = jax.block_until_ready(trainer.init_runs(trainer.run_keys(), trainer.run_ratios()))
    if hasattr(trainer.chunk, "args"):
        program, args = trainer.chunk.args(state, trainer.demos)
    else:  # a checkout before ``chunk.args`` (``--checkout``-style comparisons)
        program, args = trainer.chunk, (state, trainer.demos)
    t0 = time.perf_counter()
    lowered = program.lower(*args)
    lower_s = time.perf_counter() - t0
    trace_rows = trace_profile(program, args, a.trace_profile) if a.trace_profile else None
    with tempfile.TemporaryDirectory() as tdir:
        jax.profiler.start_trace(tdir, create_perfetto_trace=True)
        t0 = time.perf_counter()
        lowered.compile()
        compile_s = time.perf_counter() - t0
        jax.profiler.stop_trace()
        with gzip.open(next(Path(tdir).rglob("perfetto_trace.json.gz")), "rt") as f:
            events = host_events(json.load(f))
    xla = {k: v for k, v in events.items() if not k.startswith("$")}  # less Python's frames
    top = sorted(xla.items(), key=lambda kv: -kv[1][1])[: a.top]
    out = {"env": a.env, "runs": a.runs, "lfd_ratio": a.lfd_ratio, "jax": jax.__version__,
           "lower_s": lower_s,
           "compile_s": compile_s, "device": f"{jax.devices()[0].platform}, {os.cpu_count()} cores",
           "key_events": {k: events.get(k, (0, 0.0)) for k in KEY_EVENTS},
           "top_events": dict(top), "trace_profile": trace_rows}  # fmt: skip
    print(f"{a.env}, {a.runs} runs, ratio {a.lfd_ratio}: trace + lower {lower_s:.1f} s, "
          f"XLA compile {compile_s:.1f} s ({out['device']}, jax {jax.__version__})")  # fmt: skip
    for title, rows in (("key events", out["key_events"].items()), ("top events", top)):
        print(tp.render_table([title, "count", "s (summed)"],
                              [[k[:90], str(n), f"{s:.2f}"] for k, (n, s) in rows],
                              left=lambda i: i == 0))  # fmt: skip
    if trace_rows:
        print(tp.render_table(["trace + lower under cProfile: function", "calls", "s (cumulative)"],
                              [[k, str(n), f"{c:.2f}"] for k, n, c in trace_rows],
                              left=lambda i: i == 0))  # fmt: skip
    if a.json:
        tp.append_json(a.json, [out])
    return out


if __name__ == "__main__":
    main()

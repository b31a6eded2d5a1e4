"""XLA CPU compile options for the training chunk and the eval program, env by env.

For each ``--envs`` env (paper preset, ``--runs`` vmapped runs, one epoch per chunk, the CLI's
eval envs) in one process: the chunk's and the eval program's lowering, then per option set
its XLA compile (wall and process CPU seconds), the min and all of ``--repeats`` calls from
the same state, and whether the outputs are bit-identical to XLA's defaults (the first set).
Option sets:
``default`` (XLA's), ``nofusion`` (``xla_cpu_use_fusion_emitters=False``), ``O1+nofusion``
(and ``xla_backend_optimization_level=1``: the library's ``CPU_STEP_OPTIONS``); ``--sets``
picks and orders them. Each set is the whole option dict: the library's own choice
(``envs.compiler_options``: ``CPU_STEP_OPTIONS`` and an env's ``CPU_COMPILER_OPTIONS``) is
switched off here, so ``default`` is XLA's defaults for every env. Run it with XLA_FLAGS unset.

    python bench/cpu_options.py --envs hopper,swimmer --runs 1,10 --repeats 3 --json out.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import throughput as tp  # noqa: E402

SETS = {
    "default": {},
    "nofusion": {"xla_cpu_use_fusion_emitters": False},
    "O1+nofusion": {"xla_cpu_use_fusion_emitters": False, "xla_backend_optimization_level": 1},
}


def _copy(tree):
    return jax.tree.map(lambda x: x.copy() if isinstance(x, jax.Array) else x, tree)


def _bits(a, b) -> bool:
    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    return len(la) == len(lb) and all(
        np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True) for x, y in zip(la, lb)
    )


def _time_compile(lowered, options: dict):
    c0, t0 = time.process_time(), time.perf_counter()
    compiled = lowered.compile(compiler_options=options or None)
    return compiled, time.perf_counter() - t0, time.process_time() - c0


def _calls(compiled, args: tuple, repeats: int, donates: bool):
    times, out = [], None
    for _ in range(repeats):
        a = (_copy(args[0]),) + tuple(args[1:]) if donates else args
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(*a))
        times.append(time.perf_counter() - t0)
    return out, times


def bench_env(name: str, sets: list[str], repeats: int, runs: int = 1) -> list[dict]:
    from demoppo_jax import programs
    from demoppo_jax.config import TrainConfig
    from demoppo_jax.train import make_train

    env, note = tp.resolve_env(name, {})
    if env is None:
        raise SystemExit(note)
    shape = dataclasses.replace(tp.preset_shape("paper", name), chunk_epochs=1)
    cfg = tp.make_config(name, shape, int(env.episode_length), seeds=runs)
    cfg = dataclasses.replace(cfg, num_eval_envs=TrainConfig.num_eval_envs)
    own, programs.compiler_options = programs.compiler_options, lambda env, num_envs=None: None
    try:  # each set below is the whole option dict
        trainer = make_train(cfg)
        trainer.chunk, trainer.evaluate  # noqa: B018 - their jits take the options when built
    finally:
        programs.compiler_options = own
    state = jax.block_until_ready(trainer.init_runs(trainer.run_keys(), trainer.run_ratios()))
    program, chunk_args = trainer.chunk.args(state, trainer.demos)
    t0 = time.perf_counter()
    chunk_lowered = program.lower(*chunk_args)
    chunk_lower_s = time.perf_counter() - t0
    keys, episode_keys = trainer._eval_keys(jax.random.PRNGKey(0))
    eval_args = (state, keys, trainer.initial_states(episode_keys))
    t0 = time.perf_counter()
    eval_lowered = trainer.evaluate.stored.lower(*eval_args)
    eval_lower_s = time.perf_counter() - t0
    rows, ref = [], {}
    for s in sets:
        for what, lowered, args, donates, lower_s in (
            ("chunk", chunk_lowered, chunk_args, True, chunk_lower_s),
            ("eval", eval_lowered, eval_args, False, eval_lower_s),
        ):
            compiled, wall, cpu = _time_compile(lowered, SETS[s])
            out, times = _calls(compiled, args, repeats, donates)
            same = None if what not in ref else _bits(ref[what], out)
            ref.setdefault(what, out)
            rows.append(
                {
                    "env": name,
                    "runs": runs,
                    "program": what,
                    "options": s,
                    "compiler_options": SETS[s],
                    "lower_s": lower_s,
                    "compile_s": wall,
                    "compile_cpu_s": cpu,
                    "run_s": min(times),
                    "run_s_all": times,
                    "bits_as_default": same,
                }
            )
            print(
                f"{name:9s} {runs:3d} {what:5s} {s:12s} compile {wall:6.2f} s (cpu {cpu:6.2f}) "
                f"run {min(times):.3f} s {[round(t, 3) for t in times]} same={same}",
                flush=True,
            )
            del compiled, out
    return rows


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", default="hopper,swimmer,ant")
    p.add_argument("--sets", default=",".join(SETS), help=f"comma list of {', '.join(SETS)}")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--runs", default="1", help="vmapped runs per program, comma list")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    jax.config.update("jax_default_matmul_precision", "highest")  # as the CLI
    sets = [s for s in a.sets.split(",") if s]
    bad = [s for s in sets if s not in SETS]
    if bad:
        p.error(f"--sets: unknown {bad}; allowed: {', '.join(SETS)}")
    rows = []
    for name in filter(None, a.envs.split(",")):
        for r in (int(x) for x in a.runs.split(",") if x):
            rows += bench_env(name, sets, a.repeats, r)
        if a.json:  # after every env, so a cut process keeps what it measured
            Path(a.json).write_text(json.dumps({"device": _device(), "jax": jax.__version__,
                                                "xla_flags": os.environ.get("XLA_FLAGS", ""),
                                                "rows": rows}, indent=1))  # fmt: skip
    print(
        f"\ndevice: {_device()}; jax {jax.__version__}; "
        f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}"
    )
    head = [
        "env",
        "runs",
        "program",
        "options",
        "compile s",
        "compile cpu s",
        "run s",
        "bits as default",
    ]
    body = [[r["env"], str(r["runs"]), r["program"], r["options"], f"{r['compile_s']:.1f}",
             f"{r['compile_cpu_s']:.1f}", f"{r['run_s']:.3f}",
             "-" if r["bits_as_default"] is None else str(r["bits_as_default"])]
            for r in rows]  # fmt: skip
    print(tp.render_table(head, body, left=lambda i: i in (0, 2, 3)))
    return rows


def _device() -> str:
    dev = jax.devices()[0]
    return f"{dev.platform} ({dev.device_kind}, {os.cpu_count()} host cores)"


if __name__ == "__main__":
    main()

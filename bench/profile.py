"""Where one training chunk spends its device time: a JAX profiler trace summed by stage.

Compiles our trainer's chunk (the same shapes as ``bench/throughput.py``), warms it up, traces
``--calls`` calls with ``jax.profiler`` (Perfetto JSON), and maps every device kernel to the
``jax.named_scope`` of the trainer stage that emitted it (collect / prepare / demo_batch / sgd
and their parts: policy, env_step, physics, reset_pool, policy_grad, policy_adam, value_grad,
value_adam, shuffle) through the compiled HLO's ``op_name`` metadata. Prints a table of kernel
counts and device milliseconds per stage, and the device's busy vs idle share of the wall time
(idle = launch gaps and host round-trips, e.g. while-loop predicates).

    python bench/profile.py --env ant --preset brax --out /tmp/prof            # GPU
    python bench/profile.py --env ant --preset brax --name-kernels --out /tmp/prof
    python bench/profile.py --env hopper --preset tiny --out /tmp/prof         # CPU smoke
    python bench/profile.py --env hopper --preset paper --ppo unroll_length=20 \\
        --env-override ls_iterations=4 --out /tmp/prof   # 20 env steps of the paper preset
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import gzip
import json
import os
import re
import sys
import time
from pathlib import Path

import jax

sys.path.insert(0, str(Path(__file__).resolve().parent))
import throughput as tp  # noqa: E402

# innermost-last: a kernel is charged to its outermost stage and its innermost known part
STAGES = ("collect", "prepare", "demo_batch", "sgd")
PARTS = ("reset_pool", "policy", "physics", "env_step", "shuffle", "policy_grad",
         "policy_adam", "value_grad", "value_adam")  # fmt: skip
_INSTR = re.compile(r"^\s*(?:ROOT\s+)?%?([\w.\-]+)\s*=.*?op_name=\"([^\"]*)\"")


def op_names(hlo_text: str) -> dict[str, str]:
    """HLO instruction name -> its ``op_name`` metadata (the traced jax scope path)."""
    out = {}
    for line in hlo_text.splitlines():
        m = _INSTR.match(line)
        if m:
            out[m.group(1)] = m.group(2)
    return out


def classify(op_name: str) -> tuple[str, str]:
    comps = op_name.split("/")
    stage = next((c for c in comps if c in STAGES), "other")
    part = next((c for c in reversed(comps) if c in PARTS), "-")
    return stage, part


def _device_events(trace: dict) -> list[dict]:
    """Kernel and memcpy events of the device's stream lines (GPU/TPU); on a CPU, the thunks.

    A device's trace also has summary lines ("XLA Modules", "XLA Ops", "Steps") whose events
    span or repeat the kernels; only its "Stream" lines are kept when it has any.
    """
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    meta = [e for e in events if e.get("ph") == "M"]
    procs = {e["pid"]: e["args"].get("name", "") for e in meta if e.get("name") == "process_name"}
    threads = {(e["pid"], e.get("tid")): e["args"].get("name", "") for e in meta
               if e.get("name") == "thread_name"}  # fmt: skip
    dev = {p for p, n in procs.items() if "GPU" in n or "TPU" in n}
    xs = [e for e in events if e.get("ph") == "X" and "dur" in e]
    if not dev:
        return [e for e in xs if (e.get("args") or {}).get("hlo_op")]  # CPU: thunk events
    streams = {k for k, n in threads.items() if k[0] in dev and "stream" in n.lower()}
    if streams:
        return [e for e in xs if (e["pid"], e.get("tid")) in streams]
    return [e for e in xs if e["pid"] in dev]


def _busy(intervals: list[tuple[float, float]]) -> float:
    total, end = 0.0, -1e300
    for a, b in sorted(intervals):
        if b <= end:
            continue
        total += b - max(a, end)
        end = b
    return total


def summarize(
    trace: dict, names: dict[str, str], wall_s: float, calls: int, top_ops: int = 12
) -> dict:
    evs = _device_events(trace)
    by = collections.defaultdict(lambda: [0, 0.0])
    ops = collections.defaultdict(lambda: [0, 0.0])  # HLO op -> count, us
    memcpy = [0, 0.0]
    memcpy_kinds = collections.Counter()
    intervals = []
    for e in evs:
        nm, args = e.get("name", ""), e.get("args") or {}
        if nm.startswith("end: "):
            continue
        hlo = args.get("hlo_op", "")
        intervals.append((e["ts"], e["ts"] + e["dur"]))
        if "memcpy" in nm.lower():
            memcpy[0] += 1
            memcpy[1] += e["dur"]
            memcpy_kinds[nm] += 1  # the event's name gives the direction (DtoH, DtoD, ...)
            continue
        if not hlo:
            continue
        # a command buffer (a CUDA graph of fused kernels) has no HLO instruction of its name
        unnamed = hlo not in names and hlo.startswith("command_buffer")
        key = ("command_buffer", "-") if unnamed else classify(names.get(hlo, ""))
        by[key][0] += 1
        by[key][1] += e["dur"]
        ops[hlo][0] += 1
        ops[hlo][1] += e["dur"]
    busy_us = _busy(intervals)
    span_us = (max(b for _, b in intervals) - min(a for a, _ in intervals)) if intervals else 0.0
    rows = [{"stage": s, "part": p, "kernels": n // calls, "device_ms": t / 1e3 / calls}
            for (s, p), (n, t) in sorted(by.items(), key=lambda kv: -kv[1][1])]  # fmt: skip
    top = sorted(ops.items(), key=lambda kv: -kv[1][1])[:top_ops]
    return {
        "calls": calls,
        # the most executed op's count: the trips of the innermost loop (e.g. MJX's line search)
        "max_op_executions_per_call": max((n for n, _ in ops.values()), default=0) // calls,
        "kernels_per_call": sum(n for n, _ in ops.values()) // calls,
        "top_ops": [
            {
                "hlo_op": h,
                "op_name": names.get(h, "")[-160:],
                "count": n // calls,
                "device_ms": t / 1e3 / calls,
            }
            for h, (n, t) in top
        ],
        "wall_ms_per_call": wall_s * 1e3 / calls,
        "device_span_ms_per_call": span_us / 1e3 / calls,
        "device_busy_ms_per_call": busy_us / 1e3 / calls,
        "memcpy": {
            "count": memcpy[0] // calls,
            "ms": memcpy[1] / 1e3 / calls,
            "by_name": {k: n // calls for k, n in memcpy_kinds.most_common()},
        },
        "rows": rows,
    }


def format_summary(s: dict, title: str) -> str:
    busy, wall = s["device_busy_ms_per_call"], s["wall_ms_per_call"]
    lines = [f"## {title}",
             f"wall {wall:.1f} ms/call; device busy {busy:.1f} ms ({busy / max(wall, 1e-9):.0%}); "
             f"memcpy {s['memcpy']['count']} x, {s['memcpy']['ms']:.2f} ms "
             f"{s['memcpy']['by_name']}",
             "| stage | part | kernels/call | device ms/call |", "|---|---|---|---|"]  # fmt: skip
    for r in s["rows"]:
        lines.append(f"| {r['stage']} | {r['part']} | {r['kernels']} | {r['device_ms']:.2f} |")
    if s.get("env_steps_per_call"):
        n = s["env_steps_per_call"]
        lines.append(
            f"per env step: wall {wall / n:.3f} ms, device busy {busy / n:.3f} ms, "
            f"{s['kernels_per_call'] / n:.0f} kernels, {s['memcpy']['count'] / n:.1f} "
            f"memcpys; most executed op {s['max_op_executions_per_call'] / n:.0f} x"
        )
    lines += ["| top ops | count/call | device ms/call | op_name (tail) |", "|---|---|---|---|"]
    for r in s["top_ops"]:
        lines.append(
            f"| {r['hlo_op']} | {r['count']} | {r['device_ms']:.2f} | {r['op_name'][-70:]} |"
        )
    return "\n".join(lines)


def profile(config, demos, out: Path, calls: int, title: str) -> dict:
    from demoppo_jax.train import make_train

    trainer = make_train(config, demos=demos)
    state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    d = trainer.demos
    t0 = time.perf_counter()
    program, args = trainer.chunk.args(state, d)  # the reset pools are an input (or none)
    compiled = program.lower(*args).compile()
    compile_s = time.perf_counter() - t0
    names = op_names(compiled.as_text())
    for _ in range(2):  # first call + warm-up
        state, _ = compiled(*trainer.chunk.args(state, d)[1])
    jax.block_until_ready(state)
    tdir = out / re.sub(r"[^\w.-]+", "_", title)
    jax.profiler.start_trace(str(tdir), create_perfetto_trace=True)
    t0 = time.perf_counter()
    for _ in range(calls):
        state, _ = compiled(*trainer.chunk.args(state, d)[1])
    jax.block_until_ready(state)
    wall = time.perf_counter() - t0
    jax.profiler.stop_trace()
    path = next(tdir.rglob("perfetto_trace.json.gz"))
    with gzip.open(path, "rt") as f:
        trace = json.load(f)
    s = summarize(trace, names, wall, calls)
    s.update(title=title, compile_s=compile_s, epochs_per_call=config.chunk_epochs,
             env_steps_per_call=config.chunk_epochs * config.ppo.unroll_length,
             trace=str(path), hlo_ops=len(names), device=str(jax.devices()[0]),
             jax=jax.__version__, env_overrides=dict(config.env_overrides))  # fmt: skip
    return s


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="ant")
    p.add_argument("--preset", default="tiny", choices=["tiny", "paper", "massive", "brax"])
    p.add_argument("--num-envs", type=int, default=None)
    p.add_argument("--lfd-ratio", type=float, default=0.0, help="also profile LfD at this ratio")
    p.add_argument("--calls", type=int, default=1, help="traced chunk calls")
    p.add_argument("--chunk-epochs", type=int, default=1, help="epochs per traced chunk")
    p.add_argument("--ppo", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--env-override", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--matmul-precision", default=None, choices=["default", "high", "highest"])
    p.add_argument("--name-kernels", action="store_true",
                   help="GPU command buffers off: every kernel maps to its stage")  # fmt: skip
    p.add_argument("--out", default="/tmp/demoppo_profile")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    if args.name_kernels:  # read when the backend starts, i.e. before the first computation
        flags = os.environ.get("XLA_FLAGS", "")
        os.environ["XLA_FLAGS"] = f"{flags} --xla_gpu_enable_command_buffer=".strip()
    overrides = tp._ppo_overrides(p, args.ppo)
    env_overrides = tp._env_overrides(p, args.env_override)
    if args.matmul_precision:
        jax.config.update("jax_default_matmul_precision", args.matmul_precision)
    env, note = tp.resolve_env(args.env, env_overrides)
    if env is None:
        p.error(note)
    shape = tp.preset_shape(args.preset, args.env)
    if args.num_envs:
        shape = shape.with_num_envs(args.num_envs)
    shape.check()
    shape = dataclasses.replace(shape, chunk_epochs=args.chunk_epochs)
    ep_len = int(env.episode_length)
    out = Path(args.out)
    results = []
    todo = [(0.0, None, "ours")]
    if args.lfd_ratio > 0:
        demos, _ = tp.load_demos(None, args.env, env.observation_size, env.action_size, 20_000)
        todo.append((args.lfd_ratio, demos, f"ours lfd {args.lfd_ratio:g}"))
    for ratio, demos, label in todo:
        cfg = tp.make_config(args.env, shape, ep_len, ratio=ratio, ppo_overrides=overrides,
                             env_overrides=env_overrides)  # fmt: skip
        title = f"{args.env} {label} {args.preset} n={shape.num_envs}"
        s = profile(cfg, demos, out, args.calls, title)
        print(format_summary(s, title), flush=True)
        results.append(s)
        if args.json:
            Path(args.json).write_text(json.dumps(results, indent=1))
    return results


if __name__ == "__main__":
    main()

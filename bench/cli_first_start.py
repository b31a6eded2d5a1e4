"""The CLI's wait for its first logged chunk, cold, stage by stage.

Each sample runs the real CLI (``experiments.run``'s ``entry``) in a fresh process with the
compilation cache off and a fresh run directory. In that process, before the CLI starts, this
script only listens: JAX's ``jax.monitoring`` spans (each program's trace, lowering to MLIR and
XLA compile, by function name) and timestamps around ``RunSession``'s steps, the chunk and eval
calls and the first logged chunk. Nothing in the library is changed or switched on. The parent
prints a table (min over ``--repeats`` of each figure) and writes every sample to JSON.

    python bench/cli_first_start.py --repeats 2                       # env=hopper, 2 epochs
    python bench/cli_first_start.py --repeats 2 -- env=probe_reach preset=tiny
    python bench/cli_first_start.py --checkout /tmp/ref               # another checkout too

Stages (seconds from the process start; "run" = the call's wall less the compiles in it):
imports (``experiments.run``), compose (Hydra), config (TrainConfig, env build), demos,
trainer, run dir, init (the reset and init programs), outputs (logger, checkpointer), then
within the chunk loop the chunk's and the eval's trace / lower / compile / run, and "to first
chunk": the first chunk's row logged (``on_chunk``), the figure the target is about. "CLI
first chunk" is what the CLI itself prints (from the start of its chunk loop).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
EVENTS_ENV = "DEMOPPO_BENCH_EVENTS"
# the measured command: the CLI's default job cut to 2 epochs of 1 chunk each, nothing cached
BASE = ["env=hopper", "total_steps=8000", "epochs_per_chunk=1", "compilation_cache_dir=null",
        "logging.progress=false", "logging.tensorboard=false", "logging.plot=false"]  # fmt: skip
STEPS = ("resolve_config", "build_config", "check_checkpoint", "load_demos", "build_trainer",
         "load_warm_start", "restore", "write_run_dir", "init_state", "open_outputs",
         "train_chunks", "finish")  # fmt: skip
_JAX_EVENTS = {"/jax/core/compile/jaxpr_trace_duration": "trace",
               "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower",
               "/jax/core/compile/backend_compile_duration": "compile"}  # fmt: skip


# ----- the child: listen, then run the CLI ----------------------------------------------------
def _child(events_path: str, argv: list[str]) -> None:
    t0 = time.time()
    out = open(events_path, "a", buffering=1)  # noqa: SIM115 - the process ends by os._exit

    def emit(kind, name, start, end=None):
        main = threading.current_thread() is threading.main_thread()
        out.write(json.dumps({"kind": kind, "name": name, "start": start, "end": end,
                              "main": main}) + "\n")  # fmt: skip

    emit("mark", "child_start", t0)
    sys.path.insert(0, str(Path.cwd()))
    import jax.monitoring

    def on_span(event, start, end, **kw):
        if event in _JAX_EVENTS:
            emit(_JAX_EVENTS[event], kw.get("fun_name", "?"), start, end)

    jax.monitoring.register_event_time_span_listener(on_span)
    from demoppo_jax.experiments import run as cli_run

    emit("mark", "imported", time.time())
    session = cli_run.RunSession

    def timed(name, fn):
        def step(self, *a, **kw):
            s = time.time()
            try:
                return fn(self, *a, **kw)
            finally:
                emit("step", name, s, time.time())

        return step

    for name in STEPS:
        setattr(session, name, timed(name, getattr(session, name)))
    on_chunk = session._on_chunk

    def logged(self, res, state):
        on_chunk(self, res, state)
        emit("mark", f"chunk{res.chunk}_logged", time.time())

    session._on_chunk = logged
    build = session.build_trainer

    def build_trainer(self):  # the chunk and eval calls, each ended when its result is ready
        build(self)
        tr = self.trainer
        for name in ("chunk", "evaluate"):
            fn = getattr(tr, name)

            def call(*a, _fn=fn, _name=name, **kw):
                s = time.time()
                r = jax.block_until_ready(_fn(*a, **kw))
                emit("call", _name, s, time.time())
                return r

            call.__dict__.update(fn.__dict__)
            object.__setattr__(tr, name, call)  # over the cached_property's value

    session.build_trainer = build_trainer
    sys.argv = ["experiments.run", *argv]
    cli_run.entry()


# ----- the parent: samples and their table ------------------------------------------------------
def analyse(events: list[dict], t_spawn: float, t_end: float, stdout: str) -> dict:
    """One sample's stages in seconds."""
    marks = {e["name"]: e["start"] for e in events if e["kind"] == "mark"}
    steps = {e["name"]: (e["start"], e["end"]) for e in events if e["kind"] == "step"}
    t0 = marks["child_start"]
    out = {"interpreter start": t0 - t_spawn, "imports": marks["imported"] - t0}
    first_step = min((s for s, _ in steps.values()), default=marks["imported"])
    out["compose (Hydra)"] = first_step - marks["imported"]
    groups = {"config, env": ("resolve_config", "build_config", "check_checkpoint"),
              "demos": ("load_demos",), "trainer": ("build_trainer", "load_warm_start",
              "restore"), "run dir": ("write_run_dir",), "init (reset, init programs)":
              ("init_state",), "outputs": ("open_outputs",)}  # fmt: skip
    for label, names in groups.items():
        out[label] = sum(steps[n][1] - steps[n][0] for n in names if n in steps)
    jax_spans = [e for e in events if e["kind"] in ("trace", "lower", "compile")]
    main = [e for e in jax_spans if e["main"]]
    calls = [e for e in events if e["kind"] == "call"]
    for name in ("chunk", "evaluate"):
        first = next((c for c in calls if c["name"] == name), None)
        if first is None:
            continue
        inside = [e for e in main if first["start"] <= e["start"] < first["end"]]
        for kind in ("trace", "lower", "compile"):
            out[f"{name}: {kind}"] = sum(e["end"] - e["start"] for e in inside
                                         if e["kind"] == kind)  # fmt: skip
        busy = sum(e["end"] - e["start"] for e in inside)
        out[f"{name}: run (and wait)"] = first["end"] - first["start"] - busy
    # programs compiled in other threads (the eval program ahead), before the first chunk's row
    end = marks.get("chunk0_logged", t_end)
    aside = [e for e in jax_spans if not e["main"] and e["start"] < end]
    for kind in ("trace", "lower", "compile"):
        out[f"in a thread: {kind}"] = sum(e["end"] - e["start"] for e in aside
                                          if e["kind"] == kind)  # fmt: skip
    if "chunk0_logged" in marks:
        out["to first chunk"] = marks["chunk0_logged"] - t_spawn
    m = re.search(r"first chunk after ([\d.]+) s", stdout)
    out["CLI first chunk"] = float(m.group(1)) if m else None
    out["process"] = t_end - t_spawn
    out["programs"] = [
        {"kind": e["kind"], "name": e["name"], "start": round(e["start"] - t0, 3),
         "seconds": round(e["end"] - e["start"], 3), "main_thread": e["main"]}
        for e in sorted(jax_spans, key=lambda e: e["start"]) if e["end"] - e["start"] >= 0.05
    ]  # fmt: skip
    return out


def sample(checkout: Path, overrides: list[str], python: str) -> dict:
    """One cold CLI start in a fresh process and run directory."""
    tmp = Path(tempfile.mkdtemp(prefix="cli_first_start-"))
    events = tmp / "events.jsonl"
    args = [*BASE, *overrides, f"logging.run_dir={tmp / 'run'}"]
    env = {**os.environ, "JAX_COMPILATION_CACHE_DIR": "", "JAX_ENABLE_COMPILATION_CACHE": "0"}
    load = os.getloadavg()[0]
    t_spawn = time.time()
    p = subprocess.run([python, str(Path(__file__).resolve()), "--child", str(events), "--",
                        *args], cwd=checkout, env=env, capture_output=True, text=True)  # fmt: skip
    t_end = time.time()
    if p.returncode:
        sys.exit(f"the CLI failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")
    evs = [json.loads(line) for line in events.read_text().splitlines()]
    out = analyse(evs, t_spawn, t_end, p.stdout)
    out["load_before"] = load
    out["metrics_csv"] = (tmp / "run" / "metrics.csv").read_text()
    shutil.rmtree(tmp, ignore_errors=True)
    return out


def _git(checkout: Path, *args) -> str:
    try:
        return subprocess.check_output(["git", *args], cwd=checkout, text=True).strip()
    except (OSError, subprocess.CalledProcessError):
        return "-"


def _label(checkout: Path) -> str:
    """A checkout's commit, + when it has changes; a directory that is no checkout: its path."""
    commit = _git(checkout, "rev-parse", "--short", "HEAD")
    if commit == "-" or _git(checkout, "rev-parse", "--show-toplevel") != str(checkout):
        return str(checkout)
    return commit + ("+" if _git(checkout, "status", "--porcelain", "-uno") else "")


def _device() -> str:
    cpu = "?"
    try:
        cpu = next(ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo")
                   if ln.startswith("model name"))  # fmt: skip
    except (OSError, StopIteration):
        pass
    return f"{os.cpu_count()}-core CPU ({cpu}), Python {platform.python_version()}"


def _versions(python: str, checkout: Path) -> str:
    code = ("from importlib import metadata as m; print(', '.join(f'{p} ' + m.version(p) "
            "for p in ('jax', 'jaxlib', 'brax', 'mujoco', 'mujoco-mjx')))")  # fmt: skip
    return subprocess.check_output([python, "-c", code], cwd=checkout, text=True).strip()


def _mins(samples: list[dict]) -> dict:
    """Each stage's least seconds over the samples."""
    keys = [k for k in samples[0] if k not in ("programs", "metrics_csv", "load_before")]
    return {k: min(s[k] for s in samples if s.get(k) is not None) for k in keys
            if any(s.get(k) is not None for s in samples)}  # fmt: skip


def table(results: dict[str, list[dict]]) -> str:
    labels = list(results)
    keys = [k for k in next(iter(results.values()))[0]
            if k not in ("programs", "metrics_csv", "load_before")]  # fmt: skip
    rows = [f"| stage (min of {len(results[labels[0]])}) | " + " | ".join(labels) + " |",
            "|---|" + "---|" * len(labels)]  # fmt: skip
    for k in keys:
        cells = []
        for lab in labels:
            vals = [s[k] for s in results[lab] if s.get(k) is not None]
            cells.append(f"{min(vals):.2f}" if vals else "-")
        rows.append(f"| {k} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--child"]:
        return _child(argv[1], argv[3:] if argv[2:3] == ["--"] else argv[2:])
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--checkout", type=Path, action="append", default=[],
                   help="another checkout, timed alternately with this one")  # fmt: skip
    p.add_argument("--names", help="comma-separated labels of this checkout and the others")
    p.add_argument("--python", default=sys.executable)
    p.add_argument("--json", type=Path, help="default: first-start/cli-<env>-cold-<commit>.json")
    p.add_argument("overrides", nargs="*", help="CLI overrides after BASE (after --)")
    a = p.parse_args(argv)
    checkouts = [HERE, *a.checkout]
    labels = a.names.split(",") if a.names else [_label(c) for c in checkouts]
    if len(labels) != len(checkouts):
        p.error(f"--names: {len(checkouts)} labels needed")
    results: dict[str, list[dict]] = {lab: [] for lab in labels}
    for r in range(a.repeats):
        for c, lab in zip(checkouts, labels):
            s = sample(c, a.overrides, a.python)
            results[lab].append(s)
            print(f"[{r + 1}/{a.repeats}] {lab}: to first chunk {s.get('to first chunk', 0):.2f} s,"
                  f" load {s['load_before']:.2f}", flush=True)  # fmt: skip
    for lab in labels[1:]:  # the same training, bit for bit?
        same = results[lab][0]["metrics_csv"] == results[labels[0]][0]["metrics_csv"]
        print(f"metrics.csv {labels[0]} vs {lab}: {'identical' if same else 'DIFFERENT'}")
    print(table(results))
    env = next(o.split("=", 1)[1] for o in [*BASE, *a.overrides][::-1] if o.startswith("env="))
    name = f"cli-{env}-cold-{labels[0].strip('+')}.json"
    path = a.json or HERE / "bench/results/first-start" / name
    cmd = "python -m experiments.run " + " ".join([*BASE, *a.overrides, "logging.run_dir=<fresh>"])
    record = {
        "command": "python bench/cli_first_start.py " + " ".join(argv),
        "cli_command": cmd,
        "commits": labels,
        "checkouts": [str(c) for c in checkouts],
        "device": _device() + ", " + _versions(a.python, HERE),
        "date": datetime.date.today().isoformat(),
        "load_before": {lab: [s["load_before"] for s in v] for lab, v in results.items()},
        "min": {lab: _mins(v) for lab, v in results.items()},
        "samples": {
            lab: [{k: x for k, x in s.items() if k != "metrics_csv"} for s in v]
            for lab, v in results.items()
        },  # fmt: skip
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

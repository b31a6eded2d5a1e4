"""bench/profile.py: HLO op_name -> stage mapping, trace summing, a CPU run on a probe env."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load():
    sys.path.insert(0, str(ROOT / "bench"))
    spec = importlib.util.spec_from_file_location("bench_profile", ROOT / "bench" / "profile.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_op_names_and_classify():
    prof = _load()
    hlo = (
        '  %fusion.3 = f32[8]{0} fusion(%p), kind=kLoop, calls=%fc, metadata={op_name="jit(f)/'
        'while/body/collect/while/body/env_step/physics/add" source_file="x.py"}\n'
        '  ROOT custom-call.7 = f32[8,8]{1,0} custom-call(%a, %b), metadata={op_name="jit(f)/sgd/'
        'while/body/value_grad/dot_general"}\n'
        "  %param = f32[8]{0} parameter(0)\n"
    )
    names = prof.op_names(hlo)
    assert names == {
        "fusion.3": "jit(f)/while/body/collect/while/body/env_step/physics/add",
        "custom-call.7": "jit(f)/sgd/while/body/value_grad/dot_general",
    }
    assert prof.classify(names["fusion.3"]) == ("collect", "physics")  # innermost known part
    assert prof.classify(names["custom-call.7"]) == ("sgd", "value_grad")
    assert prof.classify("jit(f)/add") == ("other", "-")


def test_summarize_hand_computed():
    prof = _load()

    def ev(pid, tid, ts, dur, name, hlo=None):
        return {"ph": "X", "pid": pid, "tid": tid, "ts": ts, "dur": dur, "name": name,
                "args": {"hlo_op": hlo} if hlo else {}}  # fmt: skip

    def meta(kind, pid, name, tid=None):
        return {"ph": "M", "name": kind, "pid": pid, "tid": tid, "args": {"name": name}}

    trace = {"traceEvents": [
        meta("process_name", 1, "/device:GPU:0"), meta("process_name", 2, "/host:CPU"),
        meta("thread_name", 1, "Stream #7", 7), meta("thread_name", 1, "XLA Modules", 9),
        ev(1, 9, 0.0, 31.0, "jit_f"),  # module summary line: not a kernel
        ev(1, 7, 0.0, 10.0, "k1", "f1"), ev(1, 7, 5.0, 10.0, "k2", "f2"),
        ev(1, 7, 20.0, 5.0, "k3", "f3"), ev(1, 7, 30.0, 1.0, "MemcpyDtoH"),
        ev(1, 7, 40.0, 2.0, "cb", "command_buffer_4"),
        ev(1, 7, 43.0, 2.0, "cb", "command_buffer_4"),
        ev(2, 1, 0.0, 99.0, "host", "f1"),
    ]}  # fmt: skip
    names = {"f1": "jit/collect/env_step/physics/x", "f2": "jit/sgd/value_grad/y"}
    s = prof.summarize(trace, names, wall_s=100e-6, calls=1)
    # busy = union of [0,15], [20,25], [30,31], [40,42], [43,45] = 25 us; span 45 us; host
    # events and the module-summary line ignored
    assert s["device_busy_ms_per_call"] == pytest.approx(25e-3)
    assert s["device_span_ms_per_call"] == pytest.approx(45e-3)
    assert s["memcpy"] == {"count": 1, "ms": pytest.approx(1e-3), "by_name": {"MemcpyDtoH": 1}}
    rows = {(r["stage"], r["part"]): r for r in s["rows"]}
    assert rows[("collect", "physics")]["device_ms"] == pytest.approx(10e-3)
    assert rows[("sgd", "value_grad")]["kernels"] == 1
    assert rows[("other", "-")]["device_ms"] == pytest.approx(5e-3)
    assert "| collect | physics | 1 | 0.01 |" in prof.format_summary(s, "t")
    # a command buffer has no HLO instruction of its name: its own row, not "other"
    cb = rows[("command_buffer", "-")]
    assert cb["kernels"] == 2 and cb["device_ms"] == pytest.approx(4e-3)
    assert s["kernels_per_call"] == 5 and s["max_op_executions_per_call"] == 2
    assert [r["hlo_op"] for r in s["top_ops"]][2:] == ["f3", "command_buffer_4"]
    assert s["top_ops"][3]["count"] == 2


@pytest.mark.timeout(300)
def test_profile_probe_env_on_cpu(tmp_path):
    prof = _load()
    out = prof.main(["--env", "probe_reach", "--preset", "tiny", "--lfd-ratio", "0.2",
                     "--out", str(tmp_path), "--json", str(tmp_path / "p.json")])  # fmt: skip
    assert [r["title"].split()[1:3] for r in out] == [["ours", "tiny"], ["ours", "lfd"]]
    for r in out:
        stages = {row["stage"] for row in r["rows"] if row["kernels"] > 0}
        assert {"collect", "sgd"} <= stages, stages
        assert r["hlo_ops"] > 0 and r["wall_ms_per_call"] > 0
    assert (tmp_path / "p.json").exists()

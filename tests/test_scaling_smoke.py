"""Smoke test of ``bench/scaling.py`` on 2 forced host devices, tiny sizes, probe_reach.

probe_reach is pure JAX (not MJX): this checks the plumbing (1 vs 2 device configs, interleaved
timing, efficiency, the fixed-env-count learning-curve comparison, table and JSON), not GPU
scaling figures. About a minute on 2 CPU cores.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "bench" / "scaling.py"


def test_scaling_smoke(tmp_path, two_cpu_devices_env):
    out_json = tmp_path / "scaling.json"
    cmd = [sys.executable, str(SCRIPT), "--tiny", "--env", "probe_reach", "--devices", "1,2",
           "--repeats", "2", "--json", str(out_json)]  # fmt: skip
    out = subprocess.run(cmd, env=two_cpu_devices_env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]

    # the table is printed last, one row per (lfd, devices)
    lines = out.stdout.strip().splitlines()
    header = next(i for i, ln in enumerate(lines) if ln.startswith("env "))
    table = lines[header + 2 :]
    assert len(table) == 4, out.stdout
    for lfd in ("off", "r=0.2"):
        for dev in ("1", "2"):
            assert any(ln.split()[:3] == ["probe_reach", lfd, dev] for ln in table), out.stdout

    res = json.loads(out_json.read_text())
    assert res["num_devices"] == 2 and res["platform"] == "cpu"
    assert "scaling.py" in res["command"] and res["versions"]["jax"]
    rows = res["results"]
    assert len(rows) == 4 and not any("error" in r for r in rows), rows
    for r in rows:
        assert r["num_envs"] == 16 * r["devices"]  # total envs scale with the device count
        assert math.isfinite(r["efficiency"]) and r["efficiency"] > 0, r
        assert math.isfinite(r["steps_per_s"]) and r["compile_s"] > 0, r
        if r["devices"] == 1:
            assert r["efficiency"] == 1.0
            continue
        c = r["curve"]  # same 16 envs on 2 devices vs 1: float32 round-off only
        assert c["max_rel_diff"] < 1e-3, c
        assert c["return_max_rel_diff_all_epochs"] < 1e-3, c
        assert c["equivalent"], c

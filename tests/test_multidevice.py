"""Data-parallel path: envs sharded over 2 forced host devices match the 1-device run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).parent / "scripts" / "two_devices.py"


@pytest.mark.parametrize("ratio", [0.0, 0.25], ids=["ppo", "lfd"])
def test_two_devices_match_one(ratio, two_cpu_devices_env):
    out = subprocess.run([sys.executable, str(SCRIPT), str(ratio)], env=two_cpu_devices_env,
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["devices_2"] == [0, 1], res  # env state really sharded over both devices
    assert res["compiles"] == [1, 1], res
    # Same maths, different reduction order across devices: float32 round-off only.
    assert res["metric_diff"] < 1e-3, res
    assert res["param_diff"] < 1e-3, res

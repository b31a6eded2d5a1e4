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


SAVE_ON_SECOND_DEVICE = """
import sys, jax, jax.numpy as jnp
from demoppo_jax import checkpoint as ckpt
from demoppo_jax.config import TrainConfig
dev = jax.devices()[1]
state = {"a": jax.device_put(jnp.arange(6.0), dev), "b": jax.device_put(jnp.ones((2, 3)), dev)}
saver = ckpt.Checkpointer(sys.argv[1], keep=1)
saver.save(3, state, TrainConfig(), {"chunk": 0, "epoch": 3, "env_steps": 12})
saver.close()
"""


def test_a_checkpoint_saved_on_other_devices_restores_here(tmp_path, two_cpu_devices_env):
    """A run saved on another device set (a GPU run resumed on a CPU; here: arrays on the second
    of two host devices, restored in this one-device process) restores onto this process's
    device, instead of failing orbax's topology check."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from demoppo_jax import checkpoint as ckpt

    cmd = [sys.executable, "-c", SAVE_ON_SECOND_DEVICE, str(tmp_path)]
    out = subprocess.run(cmd, env=two_cpu_devices_env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    abstract = {"a": jax.ShapeDtypeStruct((6,), jnp.float32),
                "b": jax.ShapeDtypeStruct((2, 3), jnp.float32)}  # fmt: skip
    state, progress, step = ckpt.restore(tmp_path, abstract)
    assert step == 3 and progress["epoch"] == 3
    np.testing.assert_array_equal(state["a"], np.arange(6.0))
    np.testing.assert_array_equal(state["b"], np.ones((2, 3)))

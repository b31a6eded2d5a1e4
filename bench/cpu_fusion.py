"""MJX on a CPU with and without XLA's CPU fusion emitters (``xla_cpu_use_fusion_emitters``).

With the emitters (XLA's default), MJX's kinematics along a chain of single-hinge bodies costs
exponentially more with the chain's depth; an env whose programs compile without them declares
it (``CPU_COMPILER_OPTIONS``, JAKA's 7-body arm). Times, in one process and per compiled
program: MJX ``kinematics`` of a hinge chain of each ``--depths`` (16 envs), and one physics
step (``mjx.step``) of each ``--envs`` (16 envs); the ratio default / without.

    python bench/cpu_fusion.py                           # 2-core CPU, ~3 min
    python bench/cpu_fusion.py --depths 3,6 --envs jaka,hopper --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp

sys.path.insert(0, str(Path(__file__).parent))
import throughput as tp  # noqa: E402

OFF = {"xla_cpu_use_fusion_emitters": False}


def _chain(depth: int):
    import mujoco

    body = ('<body pos="0.1 0 0"><joint type="hinge" axis="0 0 1"/>'
            '<geom size="0.05 0.1" type="capsule"/>')  # fmt: skip
    xml = f"<mujoco><worldbody>{body * depth}{'</body>' * depth}</worldbody></mujoco>"
    return mujoco.MjModel.from_xml_string(xml)


def _time(fn, model, n: int, steps: int, options) -> tuple[float, float]:
    """(compile s, ms per call of ``fn(model, data)``) over ``n`` vmapped copies of a data."""
    from mujoco import mjx

    m = mjx.put_model(model)
    d = jax.vmap(lambda _: mjx.make_data(m))(jnp.arange(n))

    def roll(d):
        def body(d, _):  # feeds a result back, so that no call is hoisted out of the loop
            out = jax.vmap(lambda x: fn(m, x))(d)
            return d.replace(qpos=d.qpos + 1e-4 * jnp.tanh(out.xpos[:, -1, :1])), None

        return jax.lax.scan(body, d, None, length=steps)[0]

    t0 = time.perf_counter()
    compiled = jax.jit(roll, compiler_options=options).lower(d).compile()
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(compiled(d))
    t0 = time.perf_counter()
    jax.block_until_ready(compiled(d))
    return compile_s, 1e3 * (time.perf_counter() - t0) / steps


def main(argv=None) -> list[dict]:
    from mujoco import mjx
    from mujoco.mjx._src import smooth

    from demoppo_jax import envs

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--depths", default="3,4,5,6,7", help="hinge-chain depths, comma list")
    p.add_argument("--envs", default="jaka,hopper,ant,inmoov", help="envs, comma list")
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--steps", type=int, default=100, help="calls per timing")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    rows = []
    cases = [(f"kinematics, {k}-body hinge chain", smooth.kinematics, _chain(int(k)))
             for k in a.depths.split(",") if k]  # fmt: skip
    for name in filter(None, a.envs.split(",")):
        env = envs.make(name)
        model = env.mj_model if hasattr(env, "mj_model") else env.sys.mj_model
        cases.append((f"mjx.step, {name}", mjx.step, model))
    for what, fn, model in cases:
        c_on, on = _time(fn, model, a.num_envs, a.steps, None)
        c_off, off = _time(fn, model, a.num_envs, a.steps, OFF)
        rows.append({"what": what, "num_envs": a.num_envs, "ms_default": on, "ms_without": off,
                     "compile_s_default": c_on, "compile_s_without": c_off})  # fmt: skip
        print(f"{what}: {on:.3f} ms with the emitters, {off:.3f} ms without", flush=True)
    dev = jax.devices()[0]
    flags = os.environ.get("XLA_FLAGS", "")
    print(f"\ndevice: {dev.platform} ({dev.device_kind}, {os.cpu_count()} host cores); jax "
          f"{jax.__version__}; {a.num_envs} envs per call; XLA_FLAGS={flags!r}")  # fmt: skip
    head = ["what", "ms, default", "ms, no fusion emitters", "default / without", "compile s"]
    body = [[r["what"], f"{r['ms_default']:.3f}", f"{r['ms_without']:.3f}",
             f"{r['ms_default'] / r['ms_without']:.1f}x",
             f"{r['compile_s_default']:.1f} / {r['compile_s_without']:.1f}"]
            for r in rows]  # fmt: skip
    print(tp.render_table(head, body, left=lambda i: i == 0))
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()

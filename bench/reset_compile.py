"""Compile and run time of the trainer's shared reset program (``Trainer.resets``: one batched
MJX reset of 2 x runs x envs) under XLA compile options, CPU or GPU.

``train.CHEAP_CPU_COMPILE`` (no fusion emitters, backend optimisation level 0) is what the
trainer uses on the CPU for this program and for a plain init: they run once, or a few times
per chunk (its epochs' reset pools) for milliseconds, so a start waits for their compile, not
their run.

    python bench/reset_compile.py --env hopper --runs 10 --envs 4
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp

sys.path.insert(0, str(Path(__file__).parent))
from throughput import render_table  # noqa: E402

from demoppo_jax.config import TrainConfig  # noqa: E402
from demoppo_jax.train import CHEAP_CPU_COMPILE, make_env  # noqa: E402

VARIANTS = {
    "default": None,
    "no fusion emitters": {"xla_cpu_use_fusion_emitters": False},
    "optimisation level 0": {"xla_backend_optimization_level": 0},
    "both (CHEAP_CPU_COMPILE)": CHEAP_CPU_COMPILE,
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="hopper")
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--envs", type=int, default=4)
    a = p.parse_args()
    jax.config.update("jax_default_matmul_precision", "highest")  # as the CLI
    jax.config.update("jax_enable_compilation_cache", False)
    env = make_env(TrainConfig(env=a.env))
    keys = jax.random.split(jax.random.PRNGKey(0), a.runs * a.envs).reshape(a.runs, a.envs, 2)
    jax.jit(lambda k: k + 1)(keys)  # the backend is up before the first timing
    body, ref = [], None
    for name, opts in VARIANTS.items():
        fn = jax.jit(jax.vmap(env.initial_states), compiler_options=opts)
        t0 = time.perf_counter()
        lowered = fn.lower(keys)
        t1 = time.perf_counter()
        compiled = lowered.compile()
        t2 = time.perf_counter()
        jax.block_until_ready(compiled(keys))
        t3 = time.perf_counter()
        out = jax.block_until_ready(compiled(keys))
        t4 = time.perf_counter()
        leaves = jax.tree.leaves(out)
        ref = leaves if ref is None else ref
        diff = max(float(jnp.max(jnp.abs(x - y))) for x, y in zip(leaves, ref)
                   if jnp.issubdtype(x.dtype, jnp.floating) and x.size)  # fmt: skip
        body.append([name, f"{t1 - t0:.1f}", f"{t2 - t1:.1f}", f"{1e3 * (t4 - t3):.1f}",
                     f"{diff:.1e}"])  # fmt: skip
    dev = jax.devices()[0]
    print(f"{a.env}, reset of {a.runs} runs x {a.envs} envs (x2: first states and pool); "
          f"{dev.platform} ({dev.device_kind}); jax {jax.__version__}")  # fmt: skip
    head = ["compile options", "lower s", "compile s", "run ms", "max |state - default's|"]
    print(render_table(head, body, left=lambda i: i == 0))


if __name__ == "__main__":
    main()

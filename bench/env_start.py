"""Seconds to construct an env and read its observation size, two ways: Brax's
``observation_size`` (an un-jitted MJX reset) and ``envs.make``'s (an abstract trace of
``reset``, ``envs.wrappers.traced_observation_size``). A DemoPPO CLI start reads it once.

    python bench/env_start.py [--envs hopper,ant,humanoid]
"""

from __future__ import annotations

import argparse
import time

from brax import envs as brax_envs

from demoppo_jax import envs


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", default="hopper,ant,humanoid")
    args = p.parse_args()
    rows = []
    for name in args.envs.split(","):
        t0 = time.perf_counter()
        n_ours = envs.make(name).observation_size
        ours = time.perf_counter() - t0
        t0 = time.perf_counter()
        n_brax = brax_envs.get_environment(name, backend="mjx").observation_size
        brax = time.perf_counter() - t0
        assert n_ours == n_brax, (name, n_ours, n_brax)
        rows.append((name, n_ours, brax, ours))
    print(f"{'env':10s} {'obs':>5s} {'Brax s':>8s} {'envs.make s':>12s}")
    for name, n, brax, ours in rows:
        print(f"{name:10s} {n:5d} {brax:8.1f} {ours:12.2f}")


if __name__ == "__main__":
    main()

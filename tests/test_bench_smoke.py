"""Smoke test of ``bench/throughput.py``: every non-Brax part at the tiny preset on probe_reach.

probe_reach is a pure-JAX env (not MJX), so this checks the benchmark's plumbing (raw
stepping, TrainingEnv, our trainer, LfD with synthetic demos, K-means / D_p timing, vmapped
seeds, table and JSON), not MJX figures. Brax's PPO is skipped (``--skip-brax``): its compile
alone takes minutes on CPU.
"""

from __future__ import annotations

import importlib.util
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load_bench():
    spec = importlib.util.spec_from_file_location(
        "bench_throughput", ROOT / "bench" / "throughput.py"
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses need the module registered
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.timeout(120)
def test_tiny_probe_reach(tmp_path, capsys):
    bench = _load_bench()
    out = tmp_path / "bench.json"
    argv = ["--env", "probe_reach", "--preset", "tiny", "--skip-brax", "--repeats", "2",
            "--seeds", "2", "--lfd-ratio", "0.2", "--json", str(out)]  # fmt: skip
    result = bench.main(argv)

    rows = result["results"]
    errors = [r for r in rows if "error" in r]
    assert not errors, errors
    parts = {r["part"] for r in rows}
    assert {"raw", "wrapped", "ours", "lfd", "seeds"} <= parts
    assert not any(r["what"] == "brax ppo.train" for r in rows)
    for r in rows:
        if r["what"] in ("kmeans obs+act", "kmeans D_p batch"):
            assert r["compile_s"] > 0
            continue
        assert math.isfinite(r["steps_per_s"]) and r["steps_per_s"] > 0, r
        assert r["compile_s"] > 0, r
    ours = next(r for r in rows if r["what"] == "ours train chunk")
    assert ours["steps_per_chunk"] == 16 * 32 * 2  # num_envs x unroll x chunk epochs
    assert ours["finite"]
    lfd_row = next(r for r in rows if r["part"] == "lfd" and r["what"].startswith("ours"))
    assert "lfd_overhead" in lfd_row and "synthetic" in lfd_row["demos"]
    km = next(r for r in rows if r["what"] == "kmeans obs+act")
    assert km["points"] == 512 and km["kmeans_s_per_epoch"] > 0
    seeds = next(r for r in rows if r["part"] == "seeds")
    assert seeds["runs"] == 2 and seeds["cost_vs_one_seed"] > 0

    saved = json.loads(out.read_text())
    assert saved["device"] == result["device"]
    assert saved["versions"]["jax"] and saved["versions"]["brax"]
    assert "--skip-brax" in saved["command"]
    out_lines = capsys.readouterr().out.strip().splitlines()  # (Brax may print import notes)
    header = ["env", "what", "num_envs", "steps/s"]
    head = next(i for i, ln in enumerate(out_lines) if ln.split()[:4] == header)
    table = out_lines[head:]
    assert len(table) == len(rows) + 2  # header, rule, one line per row: printed last


@pytest.mark.timeout(120)
def test_stages_cover_the_epoch():
    bench = _load_bench()
    argv = ["--env", "probe_reach", "--preset", "tiny", "--repeats", "2", "--parts",
            "lfd,stages", "--lfd-ratio", "0.2"]  # fmt: skip
    rows = bench.main(argv)["results"]
    assert not [r for r in rows if "error" in r]
    stages = [r for r in rows if r["part"] == "stages"]
    whats = {r["what"] for r in stages}
    for label in ("off", "lfd"):
        assert f"stages[{label}]: whole epoch" in whats
        assert f"stages[{label}]: SGD (_sgd)" in whats
    assert "stages[lfd]: K-means+D_p (demo_batch)" in whats
    assert "stages[off]: K-means+D_p (demo_batch)" not in whats
    for label in ("off", "lfd"):
        mine = [r for r in stages if r["what"].startswith(f"stages[{label}]")]
        whole = next(r for r in mine if r["what"].endswith("whole epoch"))
        parts = [r for r in mine if r is not whole]
        assert all(r["stage_s"] > 0 for r in mine)
        assert whole["stages_sum_s"] == pytest.approx(sum(r["stage_s"] for r in parts))
        for r in parts:
            assert r["fraction_of_epoch"] == pytest.approx(r["stage_s"] / whole["stage_s"])


@pytest.mark.timeout(120)
def test_stages_without_the_whole_epoch_and_sgd_without_dp(reach_demos):
    """``bench/lfd_epoch_cost.py --stages``'s call: one timed call per stage, no whole-epoch
    row, and SGD without the D_p batch beside SGD with it (outside the stages' sum)."""
    from demoppo_jax.config import LfDConfig, PPOConfig, TrainConfig
    from demoppo_jax.train import make_train

    ppo = PPOConfig(num_envs=4, unroll_length=8, update_epochs=2, policy_hidden=(8,),
                    value_hidden=(8,))  # fmt: skip
    lfd = LfDConfig(ratio=0.3, num_clusters=3)
    cfg = TrainConfig(env="probe_reach", total_steps=ppo.batch_size, epochs_per_chunk=1,
                      num_eval_envs=0, ppo=ppo, lfd=lfd)  # fmt: skip
    tr = make_train(cfg, demos=reach_demos)
    state = tr.init_runs(tr.run_keys(), tr.run_ratios())
    rows = _load_bench().bench_stages(tr, state, 1, "probe_reach", 4, "lfd", calls=1,
                                      whole=False, without_dp=True)  # fmt: skip
    assert [r["what"].split(": ")[1] for r in rows] == [
        "rollout (collect)", "normaliser+GAE (prepare)", "K-means+D_p (demo_batch)",
        "SGD (_sgd)", "SGD without D_p",
    ]  # fmt: skip
    assert all(r["stage_s"] > 0 and r["fraction_of_epoch"] is None for r in rows)


def test_unknown_env_is_skipped_with_a_note(capsys):
    bench = _load_bench()
    result = bench.main(["--env", "no_such_robot", "--preset", "tiny", "--skip-brax"])
    (row,) = result["results"]
    assert row["skipped"] and "no_such_robot" in row["notes"]


def test_brax_shape_matches_brax_epoch():
    bench = _load_bench()
    ant = bench.preset_shape("brax", "ant")
    assert (ant.num_envs, ant.unroll_length, ant.num_minibatches, ant.updates) == (4096, 80, 32, 4)
    assert ant.steps_per_epoch == 2048 * 32 * 5
    hum = bench.preset_shape("brax", "humanoid")
    assert (hum.num_envs, hum.unroll_length, hum.num_minibatches, hum.updates) == (2048, 160, 32, 8)
    small = ant.with_num_envs(1024)
    assert small.unroll_length == 80 and small.brax_batch_size == 512


def test_cpu_fusion_bench_times_both_compiles(capsys):
    """``bench/cpu_fusion.py``'s plumbing: a 2-body chain, both compiles, one table row."""
    sys.path.insert(0, str(ROOT / "bench"))
    spec = importlib.util.spec_from_file_location(
        "bench_cpu_fusion", ROOT / "bench" / "cpu_fusion.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rows = mod.main(["--depths", "2", "--envs", "", "--steps", "2", "--num-envs", "2"])
    assert [r["what"] for r in rows] == ["kinematics, 2-body hinge chain"]
    assert rows[0]["ms_default"] > 0 and rows[0]["ms_without"] > 0
    assert "no fusion emitters" in capsys.readouterr().out


@pytest.mark.timeout(300)
def test_a_programs_second_compile_from_jaxs_cache_stores_a_runnable_executable(tmp_path):
    """The benchmark compiles the chunk ahead of time before calling it: when that compile is a
    hit in JAX's persistent cache (another process wrote it), the stored executable must still
    be compiled afresh, or the next process loads one without its kernels ("Function
    iota_convert_fusion not found")."""
    bench = ROOT / "bench" / "throughput.py"
    script = (
        "import sys, importlib.util\n"
        "from demoppo_jax.experiments.common import use_compilation_cache\n"
        "use_compilation_cache(sys.argv[1])\n"
        f"spec = importlib.util.spec_from_file_location('bt', {str(bench)!r})\n"
        "bt = importlib.util.module_from_spec(spec); sys.modules['bt'] = bt\n"
        "spec.loader.exec_module(bt)\n"
        "rows = bt.main(['--env', 'probe_reach', '--preset', 'tiny', '--repeats', '1',\n"
        "                '--parts', 'ours'])['results']\n"
        "assert not [r for r in rows if 'error' in r], rows\n"
    )  # fmt: skip
    cache = tmp_path / "xla"

    def run():
        out = subprocess.run([sys.executable, "-c", script, str(cache)], capture_output=True,
                             text=True, timeout=280)  # fmt: skip
        assert out.returncode == 0, out.stderr[-3000:]

    run()  # compiles: JAX's cache and the stored executables are written
    shutil.rmtree(cache / "executables")  # JAX's cache still holds the chunk
    run()  # its AOT compile is a hit in JAX's cache; the chunk is stored again
    assert list((cache / "executables").glob("chunk-*.pkl"))
    run()  # loads that stored chunk and runs it


@pytest.mark.timeout(240)
def test_pool_paths_and_compile_passes_benches_run(tmp_path):
    """``bench/pool_paths.py`` times both reset-pool paths of one trainer;
    ``bench/compile_passes.py`` finds XLA's compile events in the compile's trace (which ones
    depends on the flags: the suite's turn the fusion emitters off). Each in its own process
    (they set JAX's global config)."""

    def run(script, *args):
        out = tmp_path / f"{script}.json"
        cmd = [sys.executable, str(ROOT / "bench" / f"{script}.py"), "--env", "probe_reach",
               "--runs", "2", *args, "--json", str(out)]  # fmt: skip
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=200, check=False)
        assert r.returncode == 0, r.stderr[-2000:]
        (row,) = json.loads(out.read_text())
        return row

    pools = run("pool_paths", "--repeats", "2")
    assert set(pools["epoch_s"]) == {"outside", "inside"}
    assert all(len(v) == 2 and min(v) > 0 for v in pools["epoch_s"].values())
    assert pools["chunk_pools_ms"] > 0
    passes = run("compile_passes", "--top", "3", "--lfd-ratio", "0.2", "--demo-frames", "500")
    assert passes["lfd_ratio"] == 0.2
    found = [s for n, s in passes["key_events"].values() if n > 0]
    assert found and 0 < max(found) <= passes["compile_s"]
    assert passes["lower_s"] > 0 and len(passes["top_events"]) == 3


@pytest.mark.timeout(300)
def test_cpu_options_bench_compares_option_sets(tmp_path):
    """``bench/cpu_options.py`` on probe_reach: a row per runs x program x option set, each
    compiled and called; under the suite's XLA_FLAGS (no fusion emitters already) the
    ``nofusion`` set is the default's program, bit for bit. The library's own options are back
    afterwards."""
    from demoppo_jax import programs

    own = programs.compiler_options
    spec = importlib.util.spec_from_file_location(
        "bench_cpu_options", ROOT / "bench" / "cpu_options.py"
    )
    bench = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = bench
    spec.loader.exec_module(bench)
    out = tmp_path / "o.json"
    argv = ["--envs", "probe_reach", "--runs", "1,2", "--repeats", "1", "--sets",
            "default,nofusion", "--json", str(out)]  # fmt: skip
    rows = bench.main(argv)
    assert [(r["runs"], r["program"], r["options"]) for r in rows] == [
        (n, p, s) for n in (1, 2) for s in ("default", "nofusion") for p in ("chunk", "eval")
    ]
    assert all(r["compile_s"] > 0 and r["run_s"] > 0 for r in rows)
    assert [r["bits_as_default"] for r in rows if r["options"] == "nofusion"] == [True] * 4
    assert json.loads(out.read_text())["rows"] == json.loads(json.dumps(rows))
    assert programs.compiler_options is own

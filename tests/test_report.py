"""experiments.report on synthetic run directories with known answers (no training, no JAX)."""

from __future__ import annotations

import csv
import gzip
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from demoppo_jax.experiments import report as rp

EPOCHS = 200
SPE = 1000  # env steps per epoch
OFFSETS = (-0.25, 0.0, 0.25)  # per-seed offsets: exact in binary, mean 0, so mean curves are exact


def ppo_curve(epoch: np.ndarray) -> np.ndarray:
    return epoch / 2.0  # max 100 at epoch 200; x % of it at epoch 2x


def fast_curve(epoch: np.ndarray, cap: float = 100.0) -> np.ndarray:
    return np.minimum(epoch * 1.0, cap)  # reaches x at epoch x: half of PPO's steps


def write_run(
    d: Path,
    curves: dict[float, object],
    seeds=(0, 1, 2),
    epochs: int = EPOCHS,
    env: dict | None = None,
    extra: dict | None = None,
    gz: bool = False,
) -> Path:
    """A run directory as experiments.run writes it: config.yaml + metrics.csv (runs x epochs)."""
    d.mkdir(parents=True)
    cfg = {
        "env": env or {"name": "hopper", "episode_length": None},
        "ppo": {"preset": "paper", "num_envs": 4},
        "lfd": {"ratio": 0.0, "stop_epoch": 100, "threshold": 0.9, "demos": None},
        "seed": seeds[0],
        "seeds": len(seeds),
        "lfd_sweep": sorted(curves),
        "epochs_per_chunk": 10,
        "num_eval_envs": 4,
        "total_steps": epochs * SPE,
    }
    for k, v in (extra or {}).items():
        node = cfg
        *head, last = k.split(".")
        for h in head:
            node = node[h]
        node[last] = v
    (d / "config.yaml").write_text(yaml.safe_dump(cfg))
    cols = ["epoch", "env_steps", "run", "seed", "lfd_ratio", "eval/episode_reward",
            "lfd/selected_frac", "train/episode_return", "train/kl_stopped",
            "env/pressed"]  # fmt: skip
    rows, e = [], np.arange(1, epochs + 1)
    for i, s in enumerate(seeds):
        for j, (ratio, fn) in enumerate(sorted(curves.items())):
            y = fn(e) + OFFSETS[i % len(OFFSETS)]
            for k in range(epochs):
                ev = y[k] if (k + 1) % 10 == 0 else ""
                rows.append([k + 1, (k + 1) * SPE, i * len(curves) + j, s, ratio, ev,
                             0.5 if ratio else 0.0, y[k], 0.0, y[k] / 100])  # fmt: skip
    rows.sort(key=lambda r: (r[0], r[2]))
    path = d / ("metrics.csv.gz" if gz else "metrics.csv")
    with gzip.open(path, "wt", newline="") if gz else path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        w.writerows(rows)
    return d


def table(out: Path) -> list[dict]:
    with (out / "table1.csv").open() as f:
        return list(csv.DictReader(f))


def test_half_the_steps_gives_one_half(tmp_path):
    d = write_run(tmp_path / "run", {0.0: ppo_curve, 0.2: fast_curve})
    res = rp.report([str(d)], tmp_path / "out", smooth_window=1, resamples=200, plots=False)
    rows = table(tmp_path / "out")
    assert [int(r["level_pct"]) for r in rows] == [85, 70, 50, 20]
    for r in rows:
        x = int(r["level_pct"])
        # PPO's mean reaches x at epoch 2x, DemoPPO's at epoch x: 0.5 exactly
        assert float(r["ppo_steps"]) == 2 * x * SPE and float(r["demoppo_steps"]) == x * SPE
        assert float(r["ratio"]) == 0.5
        assert float(r["ci_low"]) <= 0.5 <= float(r["ci_high"]) and float(r["never_frac"]) == 0
        assert float(r["paper_ratio"]) == rp.PAPER_TABLE1["hopper"][x]
    assert "**0.50**" in res["table1"] and "| 0.52 |" in res["table1"]  # ours beside the paper's
    assert float(rows[0]["ppo_max"]) == 100.0


def test_never_reached_and_smoothing_same_for_both(tmp_path):
    d = write_run(tmp_path / "run", {0.0: ppo_curve, 0.2: lambda e: fast_curve(e, cap=60.0)})
    res = rp.report([str(d)], tmp_path / "out", smooth_window=5, resamples=200, plots=False)
    rows = {int(r["level_pct"]): r for r in table(tmp_path / "out")}
    assert math.isinf(float(rows[85]["ratio"])) and math.isinf(float(rows[70]["ratio"]))
    assert float(rows[85]["never_frac"]) == 1.0
    assert "| **85 %** | never (100 % of resamples) |" in res["table1"]
    # a trailing mean over 5 epochs lags both linear curves by 2 epochs: PPO's smoothed curve is
    # (e - 2) / 2, max 99 at epoch 200, so 50 % is 49.5: PPO at epoch 101, DemoPPO (e - 2) at 52
    assert float(rows[50]["ppo_max"]) == 99.0
    assert float(rows[50]["ratio"]) == pytest.approx(52 / 101, abs=1e-6)
    assert "trailing mean over 5 epochs" in res["table1"]


def test_eval_metric_final_auc_iqm_and_gz(tmp_path):
    a = write_run(tmp_path / "a", {0.0: ppo_curve, 0.2: fast_curve}, gz=True)
    b = write_run(tmp_path / "b", {0.0: ppo_curve, 0.2: fast_curve},
                  env={"name": "swimmer", "episode_length": None})  # fmt: skip
    res = rp.report([str(tmp_path)], tmp_path / "out", metric="eval", resamples=200)
    rows = table(tmp_path / "out")
    assert {r["env"] for r in rows} == {"hopper", "swimmer"}
    r50 = next(r for r in rows if r["env"] == "hopper" and r["level_pct"] == "50")
    assert float(r50["ratio"]) == 0.5  # eval every 10 epochs: 50 at epoch 100 vs 50
    with (tmp_path / "out" / "final.csv").open() as f:
        final = list(csv.DictReader(f))
    ppo = next(r for r in final if r["env"] == "hopper" and r["method"] == "PPO")
    # last 10 % of the 20 eval points: epochs 190, 200 -> PPO 95, 100
    assert float(ppo["final_return"]) == pytest.approx(97.5)
    demo = next(r for r in final if r["env"] == "hopper" and r["method"] != "PPO")
    assert float(demo["final_return"]) == pytest.approx(100.0)
    assert float(demo["auc_ratio"]) > 1.0
    iqm = [r for r in final if "+" in r["env"]]
    assert {r["method"] for r in iqm} == {"PPO", "DemoPPO (ratio 0.2)"}
    assert float(next(r for r in iqm if r["method"] == "PPO")["final_return"]) == pytest.approx(
        0.975
    )  # normalised by PPO's maximum (100)
    assert {p.name for p in res["figures"]} == {"curves.png", "curves_hopper.png",
                                                "curves_swimmer.png"}  # fmt: skip
    assert a.exists() and b.exists()


def test_env_metric_curves_and_levels(tmp_path):
    """--metric env/<name>: an env metric logged every epoch (JAKA's share of steps pressed)."""
    d = write_run(tmp_path / "run", {0.0: ppo_curve, 0.2: fast_curve})
    res = rp.report([str(d)], tmp_path / "out", metric="env/pressed", smooth_window=1,
                    resamples=200)  # fmt: skip
    r50 = next(r for r in table(tmp_path / "out") if r["level_pct"] == "50")
    assert float(r50["ppo_max"]) == pytest.approx(1.0) and float(r50["ratio"]) == 0.5
    assert "the env's metric env/pressed" in res["table1"]
    assert "mean env/pressed over the last 10 %" in res["final"]
    with (tmp_path / "out" / "final.csv").open() as f:
        ppo = next(r for r in csv.DictReader(f) if r["method"] == "PPO")
    assert float(ppo["final_return"]) == pytest.approx(0.95, abs=0.01)  # epochs 181-200: y/100
    assert (tmp_path / "out" / "curves_hopper.png").is_file()


def test_regenerates_byte_for_byte(tmp_path):
    d = write_run(tmp_path / "run", {0.0: ppo_curve, 0.2: fast_curve})
    rp.report([str(d)], tmp_path / "o1", resamples=300, plots=True)
    rp.report([str(d)], tmp_path / "o2", resamples=300, plots=True)
    for name in (
        "table1.md",
        "table1.csv",
        "final.md",
        "final.csv",
        "diagnostics.csv",
        "curves.png",
    ):
        assert (tmp_path / "o1" / name).read_bytes() == (tmp_path / "o2" / name).read_bytes(), name


def test_methods_by_lfd_settings_and_diagnostics(tmp_path):
    a = write_run(tmp_path / "a", {0.0: ppo_curve, 0.2: fast_curve})
    b = write_run(tmp_path / "b", {0.2: fast_curve}, extra={"lfd.stop_epoch": 100000})
    res = rp.report([str(a), str(b)], tmp_path / "out", resamples=200, plots=False)
    methods = {r["method"] for r in table(tmp_path / "out")}
    assert methods == {
        "DemoPPO (ratio 0.2, stop_epoch=100)",
        "DemoPPO (ratio 0.2, stop_epoch=100000)",
    }
    diag = res["diagnostics"]
    assert "| hopper | DemoPPO (ratio 0.2, stop_epoch=100) | guided | 100 | 0.50 |" in diag
    assert "| hopper | DemoPPO (ratio 0.2, stop_epoch=100) | after | 100 | n/a |" in diag
    assert "| hopper | PPO | whole run | 200 | n/a |" in diag


def test_guidance_methods_in_one_table(tmp_path):
    """PPO and several lfd.method runs of one env: one table, each method named; a run written
    before lfd.method existed is the kmeans method (DemoPPO)."""
    a = write_run(tmp_path / "a", {0.0: ppo_curve, 0.2: fast_curve})  # no lfd.method key
    b = write_run(tmp_path / "b", {0.2: fast_curve}, extra={"lfd.method": "dapg"})
    c = write_run(tmp_path / "c", {0.2: fast_curve}, extra={"lfd.method": "bc_init"})
    d = write_run(tmp_path / "d", {0.2: fast_curve}, extra={"lfd.method": "kmeans"})
    rp.report([str(a), str(b), str(c)], tmp_path / "out", resamples=200, plots=False)
    assert {r["method"] for r in table(tmp_path / "out")} == {
        "DemoPPO (ratio 0.2)", "DAPG (ratio 0.2)", "BC init + PPO (ratio 0.2)",
    }  # fmt: skip
    with pytest.raises(rp.ReportError, match="appear twice"):  # d's kmeans runs are a's
        rp.report([str(a), str(d)], tmp_path / "out2", resamples=200, plots=False)


def test_one_seed_runs_are_reported_without_intervals(tmp_path):
    """The README's main job trains one seed per method: its table has the point estimates, the
    intervals say n/a, and the table says why."""
    a = write_run(tmp_path / "a", {0.0: ppo_curve, 0.2: fast_curve}, seeds=(0,))
    res = rp.report([str(a)], tmp_path / "out", resamples=200, plots=False)
    rows = table(tmp_path / "out")
    assert {r["method"] for r in rows} == {"DemoPPO (ratio 0.2)"}
    assert "n/a" in res["table1"] and "One seed (hopper DemoPPO (ratio 0.2), hopper PPO)" in res[
        "table1"]  # fmt: skip
    assert "One seed" in res["final"]


@pytest.mark.parametrize(
    "case, match",
    [
        ("env_setup", "different setups"),
        ("eval_settings", "different eval settings"),
        ("steps", "different step counts.*--max-steps 100000"),
        ("no_csv", "metrics.csv is missing"),
        ("half_written", r"line 1202 has 4 fields instead of 10 \(half-written"),
        ("missing_rows", "run 1 has epochs"),
        ("env_filter", "holds env 'hopper'"),
        ("dup_seed", r"seed\(s\) \[0, 1, 2\] of one method appear twice"),
        ("no_ppo", "no PPO runs"),
        ("bad_metric", "--metric 'test'"),
        ("bare_env_metric", r"--metric 'env/': allowed: train, eval, or env/<name>"),
        ("no_env_metric", "has no column 'env/dist'"),
    ],
)
def test_clear_errors(tmp_path, case, match):
    curves = {0.0: ppo_curve, 0.2: fast_curve}
    a = write_run(tmp_path / "a", curves)
    paths, kw = [str(a)], {"metric": "eval" if case == "eval_settings" else "train"}
    if case == "env_setup":  # same env name, other env settings: a different task
        paths.append(str(write_run(tmp_path / "b", curves, seeds=(5, 6),
                                   env={"name": "hopper", "episode_length": 500})))  # fmt: skip
    elif case == "eval_settings":
        paths.append(str(write_run(tmp_path / "b", curves, seeds=(5, 6),
                                   extra={"num_eval_envs": 16})))  # fmt: skip
    elif case == "steps":
        paths.append(str(write_run(tmp_path / "b", curves, seeds=(5, 6), epochs=100)))
    elif case == "no_csv":
        (a / "metrics.csv").unlink()
    elif case == "half_written":
        with (a / "metrics.csv").open("a") as f:
            f.write("201,201000,0,0")
    elif case == "missing_rows":  # the last epoch logged for run 0 only
        lines = (a / "metrics.csv").read_text().splitlines()
        (a / "metrics.csv").write_text("\n".join(lines[:-5]) + "\n")
    elif case == "env_filter":
        kw["envs"] = ["swimmer"]
    elif case == "dup_seed":
        paths.append(str(write_run(tmp_path / "b", curves)))
    elif case == "no_ppo":
        paths = [str(write_run(tmp_path / "b", {0.2: fast_curve}))]
    elif case == "bad_metric":
        kw["metric"] = "test"
    elif case == "bare_env_metric":
        kw["metric"] = "env/"
    elif case == "no_env_metric":
        kw["metric"] = "env/dist"
    out = tmp_path / "out"
    with pytest.raises(rp.ReportError, match=match):
        rp.report(paths, out, resamples=200, plots=False, **kw)
    assert not out.exists()  # nothing written before the inputs are checked


def test_cli_error_exit(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        rp.main([str(tmp_path / "nope"), "--out", str(tmp_path / "out")])
    assert e.value.code == 2
    assert "no such file or directory" in capsys.readouterr().err


def test_settings_that_differ_between_envs_name_the_method(tmp_path):
    write_run(tmp_path / "a", {0.0: ppo_curve, 0.2: fast_curve}, extra={"lfd.demos": "a.npz"})
    write_run(tmp_path / "b", {0.0: ppo_curve, 0.2: fast_curve},
              env={"name": "swimmer", "episode_length": None},
              extra={"lfd.threshold": 1.0, "lfd.demos": "b.npz"})  # fmt: skip
    res = rp.report([str(tmp_path)], tmp_path / "out", resamples=200, plots=False)
    labels = {(r["env"], r["method"]) for r in table(tmp_path / "out")}
    # the datasets differ too, but only between envs: not part of the name
    assert labels == {("hopper", "DemoPPO (ratio 0.2, threshold=0.9)"),
                      ("swimmer", "DemoPPO (ratio 0.2, threshold=1.0)")}  # fmt: skip
    assert "| PPO | hopper, swimmer |" in res["final"]
    assert "| DemoPPO" not in res["final"].split("IQM")[1]  # different methods are not pooled


def test_committed_results_regenerate(tmp_path):
    """experiments/results/table1 is what the report computes from the committed CSVs."""
    res = Path(__file__).resolve().parents[1] / "experiments" / "results" / "table1"
    rp.report([str(res / "runs")], tmp_path, plots=False)
    for name in ("table1.csv", "final.csv", "diagnostics.csv"):
        assert (tmp_path / name).read_text() == (res / name).read_text(), name
    # the Markdown names the run directories as given; the numbers are the same
    strip = lambda s: s.replace(str(res / "runs"), "experiments/results/table1/runs")  # noqa: E731
    assert strip((tmp_path / "table1.md").read_text()) == (res / "table1.md").read_text()


def write_sweep_run(d: Path, grid: dict[str, list], curve_of, seeds=(0, 1, 2)) -> Path:
    """A run directory of a ``sweep.*`` grid: each run's swept values are its CSV columns."""
    d.mkdir(parents=True)
    cfg = {
        "env": {"name": "hopper", "episode_length": None},
        "ppo": {"preset": "paper", "num_envs": 4},
        "lfd": {"ratio": 0.2, "stop_epoch": 100, "threshold": 0.9, "demos": None, "coef": 1.0},
        "seed": seeds[0], "seeds": len(seeds), "lfd_sweep": [], "epochs_per_chunk": 10,
        "num_eval_envs": 4, "total_steps": EPOCHS * SPE,
        "sweep": {"lfd": {"coef": None, "ratio": None, "term": None}, "ppo": {"gamma": None}},
    }  # fmt: skip
    for k, v in grid.items():
        group, name = k.split(".")
        cfg["sweep"][group][name] = v
    (d / "config.yaml").write_text(yaml.safe_dump(cfg))
    points = [dict(zip(grid, vals)) for vals in itertools.product(*grid.values())]
    e = np.arange(1, EPOCHS + 1)
    rows = []
    for i, s in enumerate(seeds):
        for j, p in enumerate(points):
            y = curve_of(p)(e) + OFFSETS[i % len(OFFSETS)]
            for k in range(EPOCHS):
                ratio = p.get("lfd.ratio", 0.2)
                vals = [v for key, v in p.items() if key != "lfd.ratio"]  # as experiments.run
                rows.append([k + 1, (k + 1) * SPE, i * len(points) + j, s, ratio, *vals,
                             y[k], 0.0])  # fmt: skip
    with (d / "metrics.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["epoch", "env_steps", "run", "seed", "lfd_ratio",
                    *[k for k in grid if k != "lfd.ratio"], "train/episode_return",
                    "train/kl_stopped"])  # fmt: skip
        w.writerows(sorted(rows, key=lambda r: (r[0], r[2])))
    return d


def test_sweep_values_come_from_the_csv_and_sensitivity_ranks_them(tmp_path):
    ppo = write_run(tmp_path / "ppo", {0.0: ppo_curve})
    sweep = write_sweep_run(
        tmp_path / "sweep", {"lfd.coef": [0.1, 1], "lfd.term": ["clipped", "separate"]},
        lambda p: fast_curve if (p["lfd.coef"], p["lfd.term"]) == (1, "separate") else ppo_curve,
    )  # fmt: skip
    res = rp.report([str(ppo), str(sweep)], tmp_path / "out", smooth_window=1, resamples=200,
                    plots=True)  # fmt: skip
    r50 = {
        r["method"]: float(r["ratio"]) for r in table(tmp_path / "out") if r["level_pct"] == "50"
    }
    assert r50 == {
        "DemoPPO (ratio 0.2, coef=0.1, term=clipped)": 1.0,
        "DemoPPO (ratio 0.2, coef=0.1, term=separate)": 1.0,
        "DemoPPO (ratio 0.2, coef=1.0, term=clipped)": 1.0,
        "DemoPPO (ratio 0.2, coef=1.0, term=separate)": 0.5,  # int 1 in the CSV == 1.0
    }
    with (tmp_path / "out" / "sensitivity.csv").open() as f:
        sens = list(csv.DictReader(f))
    assert [r["settings"] for r in sens][0] == "coef=1.0; term=separate"  # best first
    assert [float(r["ratio50"]) for r in sens] == [0.5, 1.0, 1.0, 1.0]
    assert "| 1.0 | separate | 0.50 [" in res["sensitivity"]
    assert (tmp_path / "out" / "sensitivity_hopper.png").is_file()


def test_a_sweep_of_ppo_settings_is_not_one_ppo_baseline(tmp_path):
    ppo = write_run(tmp_path / "ppo", {0.0: ppo_curve})
    sweep = write_sweep_run(tmp_path / "sweep", {"ppo.gamma": [0.9, 0.99], "lfd.coef": [1]},
                            lambda p: ppo_curve)  # fmt: skip
    with pytest.raises(rp.ReportError, match=r"different setups.*ppo.gamma: None vs 0.9"):
        rp.report([str(ppo), str(sweep)], tmp_path / "out", resamples=200, plots=False)


def test_ppo_copies_in_a_sweep_count_once(tmp_path):
    """sweep.lfd.ratio=[0,0.2] x another LfD setting: the ratio-0 runs are one PPO per seed."""
    sweep = write_sweep_run(
        tmp_path / "sweep", {"lfd.ratio": [0.0, 0.2], "lfd.coef": [0.1, 1]},
        lambda p: ppo_curve if p["lfd.ratio"] == 0 else fast_curve,
    )  # fmt: skip
    rp.report([str(sweep)], tmp_path / "out", smooth_window=1, resamples=200, plots=False)
    rows = [r for r in table(tmp_path / "out") if r["level_pct"] == "50"]
    assert {r["method"]: float(r["ratio"]) for r in rows} == {
        "DemoPPO (ratio 0.2, coef=0.1)": 0.5, "DemoPPO (ratio 0.2, coef=1.0)": 0.5,
    }  # fmt: skip
    assert "PPO: 3 seeds (0, 1, 2)" in (tmp_path / "out" / "table1.md").read_text()


def test_run_learning_curve_groups_runs_by_method(tmp_path, monkeypatch):
    """A run's learning_curve.png draws one mean line (and band) per method, not one per run:
    PPO copies of a sweep (ratio 0 beside swept LfD values) are one method, each seed once."""
    from matplotlib.axes import Axes

    from demoppo_jax.experiments.logger import RunLogger

    vals = [{"lfd.coef": c} for c in (0.1, 0.1, 1.0, 1.0)] * 2
    ratios = [0.0] * 4 + [0.2] * 4
    seeds = [0, 1, 0, 1] * 2
    lg = RunLogger(tmp_path, seeds, ratios, 10, tensorboard=False, values=vals)
    assert [lg.method_of(r) for r in (0, 2, 4, 6)] == [
        "PPO", "PPO", "DemoPPO ratio 0.2 coef=0.1", "DemoPPO ratio 0.2 coef=1.0"
    ]  # fmt: skip
    lg.rows = [{"run": str(r), "env_steps": str(10 * e), "train/episode_return": str(r + e),
                "eval/episode_reward": ""} for r in range(8) for e in (1, 2)]  # fmt: skip
    lines = []
    orig = Axes.plot
    monkeypatch.setattr(
        Axes, "plot", lambda self, *a, **k: lines.append(k["label"]) or orig(self, *a, **k)
    )
    assert lg.plot(title="hopper").exists()
    assert lines == ["PPO (2 seeds)", "DemoPPO ratio 0.2 coef=0.1 (2 seeds)",
                     "DemoPPO ratio 0.2 coef=1.0 (2 seeds)"]  # fmt: skip


def test_run_bookkeeping_keys_may_differ(tmp_path):
    # a run from before compilation_cache_dir existed compares with one that has it
    ppo = write_run(tmp_path / "ppo", {0.0: ppo_curve})
    demo = write_run(tmp_path / "demo", {0.2: fast_curve}, extra={"compilation_cache_dir": "/x"})
    rp.report([str(ppo), str(demo)], tmp_path / "out", resamples=200, plots=False)
    assert {r["env"] for r in table(tmp_path / "out")} == {"hopper"}


def test_auc_ratio_is_not_given_for_negative_returns(tmp_path):
    # returns below 0 (a distance penalty): the area ratio of two negative areas ranks nothing
    neg_ppo = write_run(tmp_path / "ppo", {0.0: lambda e: ppo_curve(e) - 1000.0})
    neg_demo = write_run(tmp_path / "demo", {0.2: lambda e: fast_curve(e) - 1000.0})
    res = rp.report([str(neg_ppo), str(neg_demo)], tmp_path / "out", resamples=200, plots=False)
    assert "n/a where either area is negative" in res["final"]
    with (tmp_path / "out" / "final.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["method"] != "PPO"]
    assert rows and all(r["auc_ratio"] == "nan" for r in rows), rows

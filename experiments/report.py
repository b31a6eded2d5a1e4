"""The paper's evaluation from saved runs: ``python -m experiments.report RUN_DIR... --out DIR``.

Reads run directories only (``metrics.csv`` or ``metrics.csv.gz`` beside ``config.yaml``; a folder
argument is searched for them), groups runs by env and by method (PPO = ``lfd_ratio`` 0; DemoPPO
by its ratio and LfD settings) and writes to ``--out``:

- ``table1.md`` / ``table1.csv``: per env and DemoPPO method, the env steps DemoPPO's mean curve
  needs to reach x % of PPO's maximum mean return, divided by PPO's (the paper's Table 1), with a
  95 % bootstrap interval over seeds and the share of resamples that never reach the level;
- ``final.md`` / ``final.csv``: final return (mean of the last 10 % of epochs) per method with its
  interval, the area-under-curve ratio, and the IQM of normalised final returns pooled over envs;
- ``diagnostics.md`` / ``diagnostics.csv``: why guidance helps or not (selected fraction, D_p loss
  share, KL-stop rate, policy updates, while guidance is on and after);
- ``curves.png`` (all envs) and ``curves_<env>.png``: mean and 95 % band over seeds per method.

Intervals are ``scipy.stats.bootstrap`` percentile intervals; each method's seeds are resampled
independently (per env, for the pooled IQM).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import gzip
import io
import json
import math
import sys
import textwrap
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from demoppo_jax.config import LfDConfig, flatten
from demoppo_jax.guidance import label as method_label

LEVELS = (85, 70, 50, 20)
# The paper's Table 1: DemoPPO's / PPO's env steps to reach x % of PPO's maximum reward.
PAPER_TABLE1 = {
    "ant": {85: 1.05, 70: 1.04, 50: 0.96, 20: 0.91},
    "hopper": {85: 0.93, 70: 0.63, 50: 0.52, 20: 0.64},
    "humanoid": {85: 1.21, 70: 0.91, 50: 0.79, 20: 1.00},
    "swimmer": {85: 0.60, 70: 0.71, 50: 0.77, 20: 1.00},
}
METRICS = {"train": "train/episode_return", "eval": "eval/episode_reward"}
ENV_METRIC = "env/"  # --metric env/<name>: the env's own metric, its mean over each epoch's steps


def metric_column(metric: str) -> str:
    """The metrics.csv column of ``--metric``: train, eval, or an ``env/<name>`` column."""
    if metric in METRICS:
        return METRICS[metric]
    if metric.startswith(ENV_METRIC) and len(metric) > len(ENV_METRIC):
        return metric
    raise ReportError(
        f"--metric {metric!r}: allowed: {', '.join(METRICS)}, or {ENV_METRIC}<name> (a column "
        "of the env's own metrics, e.g. env/pressed)"
    )


def _what(metric: str, noun: str = "return") -> str:
    """How tables and axes name ``metric``: "train return", or an env metric's column."""
    return f"{metric} {noun}" if metric in METRICS else metric


def per_epoch(metric: str) -> bool:
    """Whether ``metric`` is logged every epoch (eval only after every chunk)."""
    return metric != "eval"


# LfD settings added after runs were committed: what those runs did (no held-out frames, eq. 5)
LEGACY_LFD = {"lfd.term": "unclipped", "lfd.holdout": 0.0}
# Config keys that may differ between runs compared in one env: the seeds, the LfD settings (they
# define the method), run bookkeeping. Everything else (env, ppo, precision) must match.
FREE_KEYS = (
    "seed",
    "seeds",
    "lfd_sweep",
    "sweep.",  # a sweep's per-run values come from metrics.csv (Run.config)
    "lfd.",
    "logging.",
    "resume",
    "overwrite",
    "time_limit_s",
    "total_steps",
    "num_devices",
    "init_from",
    "compilation_cache_dir",
    "epochs_per_chunk",
    "num_eval_envs",
)
EVAL_KEYS = ("epochs_per_chunk", "num_eval_envs")  # must match when --metric eval
# LfD settings that name a DemoPPO method in labels when they differ between methods
LFD_LABEL_SKIP = ("ratio", "method")
DIAGNOSTICS = {
    "lfd/selected_frac": "selected fraction",
    "lfd/loss_share": "D_p loss share",
    "lfd/dp_logprob": "D_p log-likelihood",
    "train/kl_stopped": "KL-stop rate",
    "train/policy_updates": "policy updates",
    "lfd/separate_updates": "separate D_p steps",
    "lfd/holdout_logprob": "held-out demo log-likelihood",
}


class ReportError(Exception):
    """Bad input to the report: printed as one line, exit status 2."""


# ----------------------------------------------------------------------------- loading


@dataclass
class Run:
    """One trained run (one seed of one method) read from a run directory."""

    source: str  # run directory
    index: int  # its `run` column
    seed: int
    ratio: float
    config: dict  # flattened config.yaml
    epochs: np.ndarray  # [E]
    steps: np.ndarray  # [E]
    columns: dict[str, np.ndarray]  # metric -> [E] (NaN where absent)


def find_run_dirs(paths: list[str]) -> list[Path]:
    """Run directories named by ``paths``: each itself, or the run dirs found below it."""
    found = []
    for p in map(Path, paths):
        if not p.exists():
            raise ReportError(f"{p}: no such file or directory")
        if (p / "config.yaml").exists() or _csv_path(p) is not None:
            found.append(p)
            continue
        below = sorted({c.parent for c in p.rglob("config.yaml")})
        if not below:
            raise ReportError(f"{p}: no run directory (config.yaml + metrics.csv) in it")
        found.extend(below)
    return found


def _csv_path(d: Path) -> Path | None:
    for name in ("metrics.csv", "metrics.csv.gz"):
        if (d / name).exists():
            return d / name
    return None


def _float(s: str) -> float:
    return float(s) if s not in ("", None) else math.nan


def load_runs(run_dir: Path) -> list[Run]:
    """Every run of a run directory, its rows checked complete and consistent."""
    cfg_path, csv_path = run_dir / "config.yaml", _csv_path(run_dir)
    if not cfg_path.exists():
        raise ReportError(f"{run_dir}: config.yaml is missing (not a run directory?)")
    if csv_path is None:
        raise ReportError(f"{run_dir}: metrics.csv is missing (the run logged no epoch yet?)")
    try:
        config = flatten(yaml.safe_load(cfg_path.read_text()) or {})
    except yaml.YAMLError as e:
        raise ReportError(f"{cfg_path}: not valid YAML ({e})") from None
    if "env.name" not in config:
        raise ReportError(f"{cfg_path}: no env.name (not a run config)")
    for k, v in LEGACY_LFD.items():  # a config written before the key existed
        config.setdefault(k, v)
    for f in dataclasses.fields(LfDConfig):  # keys added since, with what such runs did
        config.setdefault(f"lfd.{f.name}", f.default)
    # swept settings (sweep.<key>: [values]): each run's value is its `<key>` column
    swept = [k[len("sweep.") :] for k, v in config.items() if k.startswith("sweep.") and v]
    # variants (variants.<name>.<group>.<key>: value): each run's values are its columns too
    swept += [k for k in dict.fromkeys(".".join(k.split(".")[2:]) for k in config
                                       if k.startswith("variants.")) if k not in swept]  # fmt: skip
    if any(k.startswith("variants.") for k in config):
        swept.append("variant")
    opener = gzip.open if csv_path.suffix == ".gz" else open
    try:
        with opener(csv_path, "rt", newline="") as f:
            text = f.read()
    except (OSError, EOFError) as e:
        raise ReportError(f"{csv_path}: unreadable ({e})") from None
    reader = csv.DictReader(io.StringIO(text))
    header = reader.fieldnames or []
    need = ["epoch", "env_steps", "run", "seed", "lfd_ratio"]
    missing = [c for c in need + [k for k in swept if k != "lfd.ratio"] if c not in header]
    if missing:
        raise ReportError(
            f"{csv_path}: no column(s) {missing} (not a metrics.csv of experiments.run)"
        )
    rows = []
    for n, row in enumerate(reader, start=2):
        if None in row or any(v is None for v in row.values()):
            nf = sum(v is not None for k, v in row.items() if k is not None)
            nf += len(row.get(None, []))
            raise ReportError(
                f"{csv_path}: line {n} has {nf} fields "
                f"instead of {len(header)} (half-written? the run may have been killed mid-write)"
            )
        try:
            rows.append((int(row["epoch"]), int(float(row["env_steps"])), int(row["run"]), row))
        except ValueError:
            raise ReportError(
                f"{csv_path}: line {n} has a non-numeric epoch/env_steps/run"
            ) from None
    if not rows:
        raise ReportError(f"{csv_path}: no rows (the run logged no epoch yet?)")
    by_run: dict[int, list] = {}
    for epoch, steps, r, row in rows:
        by_run.setdefault(r, []).append((epoch, steps, row))
    epochs0 = sorted(e for e, _, _ in by_run[min(by_run)])
    runs = []
    for r, rr in sorted(by_run.items()):
        rr.sort(key=lambda t: t[0])
        epochs = np.array([t[0] for t in rr])
        if len(set(epochs.tolist())) != len(epochs):
            raise ReportError(f"{csv_path}: run {r} has duplicated epochs")
        if epochs.tolist() != epochs0:
            raise ReportError(
                f"{csv_path}: run {r} has epochs {epochs[0]}..{epochs[-1]} ({len(epochs)} rows), "
                f"run {min(by_run)} {epochs0[0]}..{epochs0[-1]} ({len(epochs0)}): half-written?"
            )
        cols = {
            c: np.array([_float(t[2][c]) for t in rr])
            for c in header
            if c not in need and c not in swept
        }
        text = ("lfd.ratio", "variant")
        values = {k: yaml.safe_load(rr[0][2][k]) for k in swept if k not in text}
        if "variant" in swept:
            values["variant"] = rr[0][2]["variant"]
        runs.append(
            Run(
                source=str(run_dir),
                index=r,
                seed=int(rr[0][2]["seed"]),
                ratio=float(rr[0][2]["lfd_ratio"]),
                config={**config, **values},
                epochs=epochs,
                steps=np.array([t[1] for t in rr]),
                columns=cols,
            )
        )
    return runs


# ----------------------------------------------------------------------------- grouping


@dataclass
class Method:
    """One method's seeds in one env, on a common step grid."""

    env: str
    key: tuple
    label: str = ""
    runs: list[Run] = field(default_factory=list)

    @property
    def is_ppo(self) -> bool:
        return self.key[0] == "PPO"

    @property
    def ratio(self) -> float:
        return 0.0 if self.is_ppo else self.key[1]

    @property
    def stop_epoch(self) -> int | None:
        return None if self.is_ppo else self.runs[0].config.get("lfd.stop_epoch")


def _method_key(run: Run) -> tuple:
    if run.ratio == 0:
        return ("PPO",)
    lfd = {k[4:]: v for k, v in run.config.items() if k.startswith("lfd.") and k != "lfd.ratio"}
    if lfd.get("demos"):
        lfd["demos"] = Path(str(lfd["demos"])).name
    # a swept value read from the CSV as 1 is the float setting 1.0
    lfd = {k: float(v) if type(v) is int and k in _FLOAT_LFD else v for k, v in lfd.items()}
    return ("DemoPPO", run.ratio, tuple(sorted((k, json.dumps(v)) for k, v in lfd.items())))


_FLOAT_LFD = {f.name for f in dataclasses.fields(LfDConfig) if str(f.type).startswith("float")}


def _differing(methods: list[Method]) -> set[str]:
    settings = [dict(m.key[2]) for m in methods if not m.is_ppo]
    return {k for s in settings for k in s if len({t.get(k) for t in settings}) > 1}


def _label(groups: dict[str, list[Method]]) -> None:
    """PPO, or DemoPPO with its ratio and the LfD settings that tell DemoPPO methods apart.

    A setting that differs between envs names the method in every env (so methods pooled over
    envs by label are the same method), except the dataset, which is naturally per env.
    """
    within = set().union(*(_differing(ms) for ms in groups.values()))
    across = _differing([m for ms in groups.values() for m in ms]) - {"demos"}
    differ = sorted((within | across) - set(LFD_LABEL_SKIP))
    for m in (m for ms in groups.values() for m in ms):
        if m.is_ppo:
            m.label = "PPO"
            continue
        s = dict(m.key[2])
        extra = "".join(f", {k}={json.loads(s[k])}" for k in differ if k in s)
        name = method_label(json.loads(s.get("method", '"kmeans"')))
        m.label = f"{name} (ratio {m.ratio:g}{extra})"


def group(runs: list[Run], metric: str, max_steps: int | None) -> dict[str, list[Method]]:
    """Runs grouped into env -> methods, every check the comparison needs done."""
    by_env: dict[str, list[Run]] = {}
    for run in runs:
        by_env.setdefault(run.config["env.name"], []).append(run)
    out = {}
    for env, env_runs in sorted(by_env.items()):
        _check_same_setup(env, env_runs, metric)
        env_runs = [_truncate(r, max_steps) for r in env_runs]
        grids = {(r.source, tuple(r.steps.tolist())) for r in env_runs}
        lengths = {g: (len(g), g[-1] if g else 0) for _, g in grids}
        if len(set(lengths.values())) > 1:
            desc = "; ".join(f"{src}: {len(g)} epochs, {g[-1]:,} steps" for src, g in sorted(grids))
            common = min(g[-1] for _, g in grids)
            raise ReportError(
                f"{env}: runs have different step counts ({desc}); pass --max-steps {common} "
                "to compare the common part"
            )
        if len({g for _, g in grids}) > 1:
            raise ReportError(f"{env}: runs log different env-step grids (steps per epoch differ)")
        methods: dict[tuple, Method] = {}
        for r in env_runs:
            key = _method_key(r)
            methods.setdefault(key, Method(env, key)).runs.append(r)
        for m in methods.values():
            if m.is_ppo:  # ratio 0 in a sweep: the other swept LfD settings are inert
                m.runs = _one_per_seed(m.runs)
            seeds = [r.seed for r in m.runs]
            dup = sorted({s for s in seeds if seeds.count(s) > 1})
            if dup:
                srcs = sorted({r.source for r in m.runs if r.seed in dup})
                raise ReportError(f"{env}: seed(s) {dup} of one method appear twice (in {srcs})")
            m.runs.sort(key=lambda r: r.seed)  # one seed: reported without intervals
        ms = sorted(methods.values(), key=lambda m: (not m.is_ppo, m.key))
        if not ms[0].is_ppo:
            raise ReportError(f"{env}: no PPO runs (lfd_ratio 0) to compare with")
        if len(ms) < 2:
            raise ReportError(f"{env}: only PPO runs; no DemoPPO (lfd_ratio > 0) to compare")
        out[env] = ms
    _label(out)
    return out


def _one_per_seed(runs: list[Run]) -> list[Run]:
    """PPO runs: the first run of each (directory, seed); a sweep over LfD settings that includes
    ratio 0 trains copies of PPO that differ only in settings PPO does not read."""
    seen, out = set(), []
    for r in runs:
        if (r.source, r.seed) not in seen:
            seen.add((r.source, r.seed))
            out.append(r)
    return out


def _check_same_setup(env: str, runs: list[Run], metric: str) -> None:
    free = FREE_KEYS if per_epoch(metric) else tuple(k for k in FREE_KEYS if k not in EVAL_KEYS)
    ref = runs[0]
    for r in runs[1:]:
        keys = sorted(set(ref.config) | set(r.config))
        bad = [
            f"{k}: {ref.config.get(k)!r} vs {r.config.get(k)!r}"
            for k in keys
            if not k.startswith(free) and ref.config.get(k) != r.config.get(k)
        ]
        if bad:
            kind = "eval settings" if all(b.split(":")[0] in EVAL_KEYS for b in bad) else "setups"
            raise ReportError(
                f"{env}: {ref.source} and {r.source} have different {kind} and cannot share one "
                f"table ({'; '.join(bad)})"
            )


def _truncate(run: Run, max_steps: int | None) -> Run:
    if max_steps is None:
        return run
    keep = run.steps <= max_steps
    if not keep.any():
        raise ReportError(f"--max-steps {max_steps}: {run.source} has no epoch at or below it")
    return Run(
        run.source,
        run.index,
        run.seed,
        run.ratio,
        run.config,
        run.epochs[keep],
        run.steps[keep],
        {k: v[keep] for k, v in run.columns.items()},
    )


# ----------------------------------------------------------------------------- curves


def _ffill(x: np.ndarray) -> np.ndarray:
    """Carries the last finite value forward along the last axis (leading NaNs stay)."""
    idx = np.where(np.isfinite(x), np.arange(x.shape[-1]), 0)
    np.maximum.accumulate(idx, axis=-1, out=idx)
    out = np.take_along_axis(x, idx, axis=-1)
    return np.where(np.isfinite(x) | (np.cumsum(np.isfinite(x), axis=-1) > 0), out, np.nan)


def smooth(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over ``window`` points of each row (NaN-aware; fewer at the start)."""
    if window <= 1:
        return x
    ok = np.isfinite(x)
    c = np.cumsum(np.where(ok, x, 0.0), axis=-1)
    n = np.cumsum(ok, axis=-1)
    c = np.concatenate([np.zeros_like(c[..., :1]), c], axis=-1)
    n = np.concatenate([np.zeros_like(n[..., :1]), n], axis=-1)
    lo = np.maximum(np.arange(x.shape[-1]) + 1 - window, 0)
    hi = np.arange(x.shape[-1]) + 1
    cnt = n[..., hi] - n[..., lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, (c[..., hi] - c[..., lo]) / cnt, np.nan)


@dataclass
class Curves:
    """Every method's smoothed per-seed curves of one env on one step grid."""

    env: str
    steps: np.ndarray  # [E']
    methods: list[Method]
    values: list[np.ndarray]  # per method [S, E']
    first_epoch: int  # grid points before this one had no finished episode in some run


def build_curves(env: str, methods: list[Method], metric: str, window: int) -> Curves:
    col = metric_column(metric)
    steps = methods[0].runs[0].steps
    raw = []
    for m in methods:
        if any(col not in r.columns for r in m.runs):
            raise ReportError(f"{env}: {m.runs[0].source} has no column {col!r}")
        raw.append(np.stack([r.columns[col] for r in m.runs]))
    keep = np.isfinite(np.concatenate(raw)).any(axis=0)  # eval: only the chunk-end rows
    if not keep.any():
        raise ReportError(f"{env}: no finite {col!r} in any run")
    steps = steps[keep]
    vals = [_ffill(smooth(v[:, keep], window)) for v in raw]
    start = int(np.argmax(np.all(np.isfinite(np.concatenate(vals)), axis=0)))
    if not np.isfinite(np.concatenate(vals)[:, -1]).all():
        raise ReportError(f"{env}: some run has no finite {col!r} at all")
    return Curves(env, steps[start:], methods, [v[:, start:] for v in vals], start)


def first_reach(mean: np.ndarray, steps: np.ndarray, level: float) -> float:
    """The first env step where ``mean`` >= ``level``; inf if never."""
    hit = np.nonzero(mean >= level)[0]
    return float(steps[hit[0]]) if hit.size else math.inf


def level_steps(ppo: np.ndarray, demo: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """[levels, 3]: PPO's steps, DemoPPO's steps, their ratio, for each x % of PPO's maximum."""
    pm, dm = ppo.mean(0), demo.mean(0)
    top = pm.max()
    out = np.full((len(LEVELS), 3), math.nan)
    if not top > 0:  # x % of a non-positive maximum is not a goal
        return out
    for i, x in enumerate(LEVELS):
        level = x * top / 100
        sp, sd = first_reach(pm, steps, level), first_reach(dm, steps, level)
        out[i] = sp, sd, sd / sp
    return out


def _bootstrap(data: tuple, statistic, n: int, seed: int):
    """scipy's percentile bootstrap; with a single seed in some sample, the point estimate alone
    (NaN interval: "n/a" in the tables, which say why)."""
    from types import SimpleNamespace

    from scipy import stats

    if min(len(d) for d in data) < 2:
        with np.errstate(all="ignore"):
            point = np.asarray(statistic(*data), float)
        nan = np.full(point.shape, math.nan)
        return SimpleNamespace(bootstrap_distribution=point[..., None],
                               confidence_interval=SimpleNamespace(low=nan, high=nan))  # fmt: skip

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        return stats.bootstrap(
            data,
            statistic,
            n_resamples=n,
            method="percentile",
            vectorized=False,
            paired=False,
            rng=np.random.default_rng(seed),
        )


def _idx(a: np.ndarray) -> np.ndarray:
    return np.arange(len(a))


# ----------------------------------------------------------------------------- statistics


@dataclass
class Comparison:
    env: str
    ppo: Method
    demo: Method
    ppo_max: float
    steps: np.ndarray  # [levels, 3] point estimates (ppo steps, demo steps, ratio)
    ci: np.ndarray  # [levels, 2]
    never: np.ndarray  # [levels] share of resamples in which DemoPPO never reaches
    auc_ratio: float
    auc_ci: tuple[float, float]


def compare(c: Curves, n_resamples: int, seed: int) -> list[Comparison]:
    ppo_v = c.values[0]
    out = []
    for m, demo_v in zip(c.methods[1:], c.values[1:]):
        est = level_steps(ppo_v, demo_v, c.steps)

        def stat(i, j, demo_v=demo_v):
            return level_steps(ppo_v[i], demo_v[j], c.steps)[:, 2]

        res = _bootstrap((_idx(ppo_v), _idx(demo_v)), stat, n_resamples, seed)
        dist = res.bootstrap_distribution  # [levels, n]
        never = np.isinf(dist).mean(axis=1)
        ci = np.stack([res.confidence_interval.low, res.confidence_interval.high], axis=1)
        ci[np.isnan(est[:, 2])] = math.nan

        def auc(i, j, demo_v=demo_v):
            da = np.trapezoid(demo_v[j].mean(0), c.steps)
            pa = np.trapezoid(ppo_v[i].mean(0), c.steps)
            return da / pa if pa > 0 and da >= 0 else math.nan  # signed areas rank nothing

        a = _bootstrap((_idx(ppo_v), _idx(demo_v)), auc, n_resamples, seed)
        out.append(
            Comparison(
                c.env,
                c.methods[0],
                m,
                float(ppo_v.mean(0).max()),
                est,
                ci,
                never,
                float(auc(_idx(ppo_v), _idx(demo_v))),
                (float(a.confidence_interval.low), float(a.confidence_interval.high)),
            )
        )
    return out


def final_returns(m: Method, metric: str) -> np.ndarray:
    """[S] each seed's mean return over the last 10 % of its epochs (at least one)."""
    col = metric_column(metric)
    vals = []
    for r in m.runs:
        v = r.columns[col][np.isfinite(r.columns[col])]
        vals.append(v[-max(1, math.ceil(0.1 * len(v))) :].mean() if v.size else math.nan)
    return np.array(vals)


def mean_ci(x: np.ndarray, n: int, seed: int) -> tuple[float, float, float]:
    res = _bootstrap((x,), np.mean, n, seed)
    return float(x.mean()), float(res.confidence_interval.low), float(res.confidence_interval.high)


def iqm_ci(scores: list[np.ndarray], n: int, seed: int) -> tuple[float, float, float]:
    """IQM (25 % trimmed mean) of scores pooled over envs; each env's seeds resampled apart."""
    from scipy import stats

    def iqm(*xs):
        return stats.trim_mean(np.concatenate(xs), 0.25)

    res = _bootstrap(tuple(scores), iqm, n, seed)
    return (
        float(iqm(*scores)),
        float(res.confidence_interval.low),
        float(res.confidence_interval.high),
    )


# ----------------------------------------------------------------------------- writing


def _g(x: float, nd: int = 2) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if math.isinf(x):
        return "∞" if x > 0 else "-∞"
    return f"{x:.{nd}f}"


def _steps(x: float) -> str:
    return "never" if math.isinf(x) else ("n/a" if math.isnan(x) else f"{x:,.0f}")


def _csv(path: Path, header: list[str], rows: list[list]) -> None:
    def cell(v):
        return f"{v:.6g}" if isinstance(v, float) else v

    with path.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        w.writerows([[cell(v) for v in row] for row in rows])


# set by report() when a method has one seed: the tables say why their intervals are n/a
ONE_SEED_NOTE: list[str] = []


def _write(out: Path, stem: str, lines: list[str], header: list[str], rows: list[list]) -> str:
    """``<stem>.md`` from ``lines`` and ``<stem>.csv`` from ``header`` + ``rows``; the Markdown."""
    text = "\n".join(lines + ONE_SEED_NOTE) + "\n"
    (out / f"{stem}.md").write_text(text)
    _csv(out / f"{stem}.csv", header, rows)
    return text


def _method_desc(m: Method) -> str:
    seeds = [r.seed for r in m.runs]
    return f"{m.label}: {len(seeds)} seeds ({', '.join(map(str, seeds))})"


def write_table1(out: Path, comps: list[Comparison], curves: dict, opts) -> str:
    metric_desc = {
        "train": "training episode return (mean of the episodes that finished in each epoch, "
        "the paper's 'cumulative episode rewards')",
        "eval": "deterministic evaluation return (logged after every chunk)",
    }.get(
        opts.metric,
        f"the env's metric {opts.metric} (its mean over each epoch's env steps; the levels "
        "below assume higher is better: for a metric where lower is better read the curves and "
        "the final values)",
    )
    unit = "epochs" if per_epoch(opts.metric) else "evaluations"
    lines = [
        "# Table 1: env steps DemoPPO needs / PPO needs to reach x % of PPO's maximum mean return",
        "",
        f"- Curve: {metric_desc}, mean over seeds; each run smoothed by a trailing mean over "
        f"{opts.smooth} {unit}, the same for every method.",
        "- Level: x % of the maximum of PPO's mean curve; steps: the first logged step where a "
        "method's mean curve reaches it; ratio < 1: DemoPPO is faster.",
        f"- Interval: 95 % percentile bootstrap over seeds (scipy.stats.bootstrap, "
        f"{opts.resamples} resamples, each method's seeds resampled independently, seed "
        f"{opts.seed}); 'never' = share of resamples in which DemoPPO's mean curve never reaches "
        "the level (their ratio counts as ∞).",
        "",
    ]
    head = ["x % of PPO max"]
    for c in comps:
        head += [f"{c.env}: {c.demo.label}", "paper"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    rows_csv = []
    for i, x in enumerate(LEVELS):
        cells = [f"**{x} %**"]
        for c in comps:
            r, (lo, hi), nv = c.steps[i, 2], c.ci[i], c.never[i]
            if math.isinf(r):
                cell = f"never ({100 * nv:.0f} % of resamples)"
            else:
                cell = f"**{_g(r)}** [{_g(lo)}, {_g(hi)}]"
                if nv > 0 and not math.isnan(r):
                    cell += f" (never in {'< 1' if nv < 0.01 else f'{100 * nv:.0f}'} %)"
            paper = PAPER_TABLE1.get(c.env, {}).get(x)
            cells += [cell, _g(paper) if paper is not None else "–"]
            rows_csv.append(
                [
                    c.env,
                    c.demo.label,
                    x,
                    c.ppo_max,
                    c.steps[i, 0],
                    c.steps[i, 1],
                    r,
                    lo,
                    hi,
                    nv,
                    "" if paper is None else paper,
                ]
            )
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Steps behind the ratios:", ""]
    lines += [
        "| env | method | PPO max | " + " | ".join(f"{x} %: PPO / DemoPPO" for x in LEVELS) + " |",
        "|" + "---|" * (3 + len(LEVELS)),
    ]
    for c in comps:
        cells = [c.env, c.demo.label, f"{c.ppo_max:.1f}"]
        cells += [f"{_steps(c.steps[i, 0])} / {_steps(c.steps[i, 1])}" for i in range(len(LEVELS))]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Runs:", ""]
    for env, cv in curves.items():
        first = (
            f"; the first {cv.first_epoch} logged points are left out (no finished episode "
            "in some run)"
            if cv.first_epoch
            else ""
        )
        lines.append(
            f"- {env} ({len(cv.steps)} points up to {cv.steps[-1]:,} steps{first}): "
            + "; ".join(_method_desc(m) for m in cv.methods)
            + ". From: "
            + ", ".join(sorted({r.source for m in cv.methods for r in m.runs}))
        )
    return _write(
        out,
        "table1",
        lines,
        [
            "env",
            "method",
            "level_pct",
            "ppo_max",
            "ppo_steps",
            "demoppo_steps",
            "ratio",
            "ci_low",
            "ci_high",
            "never_frac",
            "paper_ratio",
        ],
        rows_csv,
    )


def write_final(out: Path, groups: dict, curves: dict, comps: list[Comparison], opts) -> str:
    lines = [
        "# Final return and area under the curve",
        "",
        f"Final return: each seed's mean {_what(opts.metric)} over the last 10 % of its logged "
        "epochs, then the mean over seeds with a 95 % bootstrap interval. AUC ratio: the area "
        "under DemoPPO's mean (smoothed) curve over PPO's, on the common step grid "
        "(> 1: DemoPPO collects more return over the run; n/a where either area is negative, "
        "e.g. distance penalties).",
        "",
        "| env | method | seeds | final return [95 % CI] | AUC ratio vs PPO [95 % CI] |",
        "|---|---|---|---|---|",
    ]
    rows_csv = []
    auc = {(c.env, c.demo.label): c for c in comps}
    for env, methods in groups.items():
        for m in methods:
            f = final_returns(m, opts.metric)
            mu, lo, hi = mean_ci(f, opts.resamples, opts.seed)
            c = auc.get((env, m.label))
            a = f"{_g(c.auc_ratio)} [{_g(c.auc_ci[0])}, {_g(c.auc_ci[1])}]" if c else "–"
            lines.append(f"| {env} | {m.label} | {len(f)} | {mu:.1f} [{lo:.1f}, {hi:.1f}] | {a} |")
            rows_csv.append(
                [
                    env,
                    m.label,
                    len(f),
                    mu,
                    lo,
                    hi,
                    c.auc_ratio if c else "",
                    c.auc_ci[0] if c else "",
                    c.auc_ci[1] if c else "",
                ]
            )
    if len(groups) > 1:
        lines += [
            "",
            "IQM over envs of the final return normalised by PPO's maximum mean return "
            "in that env (the Table-1 reference), each env's seeds resampled apart "
            "(stratified bootstrap):",
            "",
            "| method | envs | IQM [95 % CI] |",
            "|---|---|---|",
        ]
        labels = [m.label for m in next(iter(groups.values()))]
        for label in labels:
            envs = [e for e, ms in groups.items() if any(m.label == label for m in ms)]
            if len(envs) < 2:
                continue
            scores = []
            for e in envs:
                top = float(curves[e].values[0].mean(0).max())  # PPO's, as in Table 1
                m = next(m for m in groups[e] if m.label == label)
                scores.append(final_returns(m, opts.metric) / top)
            mu, lo, hi = iqm_ci(scores, opts.resamples, opts.seed)
            lines.append(f"| {label} | {', '.join(envs)} | {mu:.3f} [{lo:.3f}, {hi:.3f}] |")
            rows_csv.append(["+".join(envs), label, sum(map(len, scores)), mu, lo, hi, "", "", ""])
    return _write(
        out,
        "final",
        lines,
        [
            "env",
            "method",
            "seeds",
            "final_return",
            "ci_low",
            "ci_high",
            "auc_ratio",
            "auc_ci_low",
            "auc_ci_high",
        ],
        rows_csv,
    )


def write_diagnostics(out: Path, groups: dict, opts) -> str:
    lines = [
        "# What the guidance did",
        "",
        "Per method, the mean over seeds and epochs while guidance is on (the first "
        "lfd.stop_epoch epochs) and after it (n/a: no guidance). Selected fraction: D_p "
        "frames / sampled demo frames; D_p loss share: "
        "|D_p term| / (|PPO surrogate| + |D_p term|); KL-stop rate: share of epochs whose policy "
        "updates stopped early at 1.5 × target KL; policy updates: policy SGD steps per epoch; "
        "separate D_p steps: lfd.term=separate's steps per epoch; held-out demo log-likelihood: "
        "the policy's mean log pi(a|s) on demo frames never sampled for D_p.",
        "",
        "| env | method | phase | epochs | " + " | ".join(DIAGNOSTICS.values()) + " |",
        "|" + "---|" * (4 + len(DIAGNOSTICS)),
    ]
    rows_csv = []
    for env, methods in groups.items():
        for m in methods:
            epochs = m.runs[0].epochs
            stop = m.stop_epoch
            phases = [("whole run", epochs > 0)]
            if stop is not None and 0 < stop <= epochs[-1]:
                phases = [("guided", epochs <= stop), ("after", epochs > stop)]
            for name, sel in phases:
                vals = []
                for col in DIAGNOSTICS:
                    lfd_col = col.startswith("lfd/")
                    if (
                        all(col in r.columns for r in m.runs)
                        and sel.any()
                        and not (lfd_col and (m.is_ppo or name == "after"))
                    ):
                        with warnings.catch_warnings():
                            warnings.simplefilter("ignore")
                            v = float(np.nanmean([r.columns[col][sel] for r in m.runs]))
                    else:
                        v = math.nan
                    vals.append(v)
                lines.append(
                    f"| {env} | {m.label} | {name} | {int(sel.sum())} | "
                    + " | ".join(_g(v) for v in vals)
                    + " |"
                )
                rows_csv.append([env, m.label, name, int(sel.sum()), *vals])
    return _write(
        out,
        "diagnostics",
        lines,
        ["env", "method", "phase", "epochs", *[k.replace("/", "_") for k in DIAGNOSTICS]],
        rows_csv,
    )


def _settings(comps: list[Comparison]) -> list[str]:
    """The LfD settings (and the ratio) in which one env's DemoPPO methods differ."""
    keys = sorted(_differing([c.demo for c in comps]) - {"demos"})
    return (["ratio"] if len({c.demo.ratio for c in comps}) > 1 else []) + keys


def _setting(m: Method, key: str):
    return m.ratio if key == "ratio" else json.loads(dict(m.key[2]).get(key, "null"))


def _last_mean(m: Method, col: str) -> float:
    """Mean over seeds of each seed's mean over its last 10 % of epochs (NaN if absent)."""
    if any(col not in r.columns for r in m.runs):
        return math.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        v = [r.columns[col][-max(1, math.ceil(0.1 * len(r.epochs))) :] for r in m.runs]
        return float(np.nanmean(np.concatenate(v)))


def write_sensitivity(out: Path, comps: list[Comparison], opts) -> tuple[str, list[Path]]:
    """Per env with >= 2 DemoPPO methods: one row per method (its differing settings, Table 1's
    50 % and 20 % ratios, final return and AUC vs PPO, the guidance diagnostics), best first;
    and ``sensitivity_<env>.png``: the 50 % ratio against each differing setting."""
    by_env: dict[str, list[Comparison]] = {}
    for c in comps:
        by_env.setdefault(c.env, []).append(c)
    by_env = {e: cs for e, cs in by_env.items() if len(cs) >= 2}
    if not by_env:
        return "", []
    i50, i20 = LEVELS.index(50), LEVELS.index(20)
    lines = [
        "# Sensitivity: every DemoPPO setting against PPO",
        "",
        "Per env, one row per DemoPPO method, sorted by the 50 % ratio of Table 1 (steps to 50 % "
        "of PPO's maximum mean return, DemoPPO / PPO; 95 % bootstrap interval), then by the AUC "
        "ratio. Final: mean return over the last 10 % of epochs, DemoPPO / PPO. KL-stop, D_p "
        "share: means over the run; held-out log-lik.: the policy's mean log-likelihood of demo "
        "frames never sampled for D_p, over the last 10 % of epochs (first epoch in brackets).",
        "",
    ]
    header = ["env", "settings", "ratio50", "ci50_low", "ci50_high", "ratio20", "ci20_low",
              "ci20_high", "final", "final_ppo", "auc_ratio", "auc_ci_low", "auc_ci_high",
              "kl_stopped", "ppo_kl_stopped", "loss_share", "holdout_logprob",
              "holdout_logprob_first"]  # fmt: skip
    rows_csv, paths = [], []
    for env, cs in by_env.items():
        keys = _settings(cs)
        ppo = cs[0].ppo
        f_ppo = float(final_returns(ppo, opts.metric).mean())

        def order(c):
            r = c.steps[i50, 2]
            return (math.isnan(r), r, -c.auc_ratio)

        cs = sorted(cs, key=order)
        lines += [
            f"## {env} (PPO: final {f_ppo:.1f}, KL-stop "
            f"{_g(_last_mean(ppo, 'train/kl_stopped'))} over the last 10 %)",
            "",
            "| " + " | ".join(keys) + " | 50 % ratio [CI] | 20 % ratio [CI] | final / PPO | "
            "AUC ratio [CI] | KL-stop | D_p share | held-out log-lik. |",
            "|" + "---|" * (len(keys) + 7),
        ]
        for c in cs:
            m = c.demo
            f = float(final_returns(m, opts.metric).mean())
            kl = _mean_col(m, "train/kl_stopped")
            share = _mean_col(m, "lfd/loss_share")
            ho = _last_mean(m, "lfd/holdout_logprob")
            ho0 = _first_mean(m, "lfd/holdout_logprob")
            vals = [_setting(m, k) for k in keys]
            cells = [str(v) for v in vals] + [
                f"{_g(c.steps[i50, 2])} [{_g(c.ci[i50, 0])}, {_g(c.ci[i50, 1])}]",
                f"{_g(c.steps[i20, 2])} [{_g(c.ci[i20, 0])}, {_g(c.ci[i20, 1])}]",
                _g(f / f_ppo) if f_ppo else "n/a",
                f"{_g(c.auc_ratio)} [{_g(c.auc_ci[0])}, {_g(c.auc_ci[1])}]",
                _g(kl), _g(share), f"{_g(ho)} ({_g(ho0)})",
            ]  # fmt: skip
            lines.append("| " + " | ".join(cells) + " |")
            rows_csv.append([
                env, "; ".join(f"{k}={v}" for k, v in zip(keys, vals)), c.steps[i50, 2],
                c.ci[i50, 0], c.ci[i50, 1], c.steps[i20, 2], c.ci[i20, 0], c.ci[i20, 1], f,
                f_ppo, c.auc_ratio, c.auc_ci[0], c.auc_ci[1], kl,
                _mean_col(ppo, "train/kl_stopped"), share, ho, ho0,
            ])  # fmt: skip
        lines.append("")
        if opts.plots and keys:
            paths.append(_plot_sensitivity(out, env, cs, keys, i50))
    return _write(out, "sensitivity", lines, header, rows_csv), paths


def _first_mean(m: Method, col: str) -> float:
    if any(col not in r.columns for r in m.runs):
        return math.nan
    return float(np.mean([r.columns[col][0] for r in m.runs]))


def _mean_col(m: Method, col: str) -> float:
    if any(col not in r.columns for r in m.runs):
        return math.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(np.nanmean([r.columns[col] for r in m.runs]))


def _plot_sensitivity(out: Path, env: str, cs: list[Comparison], keys: list[str], i: int) -> Path:
    """Row 1: the ``LEVELS[i]`` % ratio, row 2: the AUC ratio, against each differing setting."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def value_order(key):
        vals = {json.dumps(_setting(c.demo, key)): _setting(c.demo, key) for c in cs}
        numeric = all(isinstance(v, (int, float)) for v in vals.values())
        return sorted(vals, key=lambda k: vals[k] if numeric else k)

    fig, axes = plt.subplots(2, len(keys), figsize=(3.2 * len(keys), 6), squeeze=False)
    for col, key in enumerate(keys):
        values = value_order(key)
        for j, c in enumerate(cs):
            x = values.index(json.dumps(_setting(c.demo, key))) + 0.5 * (j / len(cs) - 0.5)
            for row, (y, (lo, hi)) in enumerate(
                ((c.steps[i, 2], c.ci[i]), (c.auc_ratio, c.auc_ci))
            ):
                if not math.isfinite(y):
                    continue
                lo, hi = (y if not math.isfinite(v) else v for v in (lo, hi))
                axes[row][col].errorbar(x, y, yerr=[[y - lo], [max(hi - y, 0)]], fmt="o", ms=3,
                                        lw=0.8, color="C3" if j == 0 else "C0")  # fmt: skip
        for row in range(2):
            ax = axes[row][col]
            ax.axhline(1.0, color="k", lw=0.8, ls=":")
            ax.set_xticks(range(len(values)), [json.loads(v) for v in values], fontsize=8)
            ax.set_xlabel(key)
            ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(f"steps to {LEVELS[i]} % / PPO's (< 1: faster)")
    axes[1][0].set_ylabel("AUC / PPO's (> 1: more return)")
    fig.suptitle(f"{env}: every DemoPPO method (red: first in sensitivity.md), 95 % bootstrap "
                 "intervals", fontsize=9)  # fmt: skip
    fig.tight_layout()
    p = out / f"sensitivity_{env}.png"
    fig.savefig(p, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return p


def plot(out: Path, curves: dict, comps: list[Comparison], opts) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import stats

    def band(v):
        if len(v) < 2:
            return v[0], v[0]
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            r = stats.bootstrap(
                (v,),
                np.mean,
                axis=0,
                vectorized=True,
                method="percentile",
                n_resamples=1000,
                rng=np.random.default_rng(opts.seed),
            )
        return r.confidence_interval.low, r.confidence_interval.high

    def draw(ax, cv):
        for i, (m, v) in enumerate(zip(cv.methods, cv.values)):
            lo, hi = band(v)
            label = textwrap.fill(f"{m.label} ({len(v)} seed{'s' if len(v) > 1 else ''})", 60)
            ax.plot(cv.steps, v.mean(0), color=f"C{i}", lw=1.4, label=label)
            ax.fill_between(cv.steps, lo, hi, color=f"C{i}", alpha=0.2, lw=0)
            stop = m.stop_epoch
            if stop is not None:
                spe = m.runs[0].steps[0] / m.runs[0].epochs[0]
                if stop * spe <= cv.steps[-1]:
                    ax.axvline(stop * spe, color=f"C{i}", ls=":", lw=1)
        ax.set_title(cv.env)
        ax.set_xlabel("env steps")
        ax.set_ylabel(_what(opts.metric, "episode return"))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.22))

    paths = []
    meta = {"Software": None}
    for env, cv in curves.items():
        fig, ax = plt.subplots(figsize=(6, 4))
        draw(ax, cv)
        fig.tight_layout()
        p = out / f"curves_{env}.png"
        fig.savefig(p, dpi=110, metadata=meta, bbox_inches="tight")
        plt.close(fig)
        paths.append(p)
    n = len(curves)
    cols = min(n, 2)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 4 * rows), squeeze=False)
    for ax, cv in zip(axes.flat, curves.values()):
        draw(ax, cv)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle(
        f"mean and 95 % bootstrap band over seeds; dotted: guidance off (smoothing {opts.smooth})",
        fontsize=9,
    )
    fig.tight_layout()
    p = out / "curves.png"
    fig.savefig(p, dpi=110, metadata=meta, bbox_inches="tight")
    plt.close(fig)
    return [p, *paths]


# ----------------------------------------------------------------------------- entry point


def report(
    paths: list[str],
    out: str | Path,
    metric: str = "train",
    smooth_window: int | None = None,
    max_steps: int | None = None,
    resamples: int = 5000,
    seed: int = 0,
    envs: list[str] | None = None,
    plots: bool = True,
) -> dict:
    """Writes every table and figure to ``out``; returns {name: text or path}."""
    metric_column(metric)  # a clear error for an unknown --metric
    window = (5 if per_epoch(metric) else 1) if smooth_window is None else smooth_window
    if not isinstance(window, int) or window < 1:
        raise ReportError(f"--smooth {window!r}: must be an integer >= 1 (1 = no smoothing)")
    if max_steps is not None and max_steps < 1:
        raise ReportError(f"--max-steps {max_steps}: must be >= 1")
    if resamples < 100:
        raise ReportError(f"--resamples {resamples}: must be >= 100")
    opts = argparse.Namespace(
        metric=metric, smooth=window, resamples=resamples, seed=seed, plots=plots
    )
    runs = [r for d in find_run_dirs(paths) for r in load_runs(d)]
    if envs:
        other = sorted(
            {(r.config["env.name"], r.source) for r in runs if r.config["env.name"] not in envs}
        )
        if other:
            raise ReportError(
                f"--env {','.join(envs)}: {other[0][1]} holds env {other[0][0]!r}; one table "
                "takes only the envs asked for"
            )
    groups = group(runs, metric, max_steps)
    single = sorted({f"{env} {m.label}" for env, ms in groups.items() for m in ms
                     if len(m.runs) < 2})  # fmt: skip
    note = f"One seed ({', '.join(single)}): no interval can be computed; those cells say n/a."
    ONE_SEED_NOTE[:] = ["", note] if single else []
    curves = {env: build_curves(env, ms, metric, window) for env, ms in groups.items()}
    comps = [c for cv in curves.values() for c in compare(cv, resamples, seed)]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = {
        "table1": write_table1(out, comps, curves, opts),
        "final": write_final(out, groups, curves, comps, opts),
        "diagnostics": write_diagnostics(out, groups, opts),
    }
    sens, sens_figs = write_sensitivity(out, comps, opts)
    if sens:
        res["sensitivity"] = sens
    if plots:
        res["figures"] = plot(out, curves, comps, opts) + sens_figs
    return res


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(
        prog="python -m experiments.report",
        description=__doc__.split("\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("paths", nargs="+", help="run directories, or folders holding them")
    p.add_argument("--out", required=True, help="folder for the tables and figures")
    p.add_argument(
        "--metric",
        default="train",
        help="train (default) | eval | env/<name> (an env metric, e.g. env/pressed)",
    )
    p.add_argument(
        "--smooth",
        type=int,
        default=None,
        help="trailing-mean window in logged points (default 5 per-epoch metrics, 1 for eval)",
    )
    p.add_argument("--max-steps", type=int, default=None, help="use only epochs up to this step")
    p.add_argument("--resamples", type=int, default=5000, help="bootstrap resamples")
    p.add_argument("--seed", type=int, default=0, help="bootstrap random seed")
    p.add_argument(
        "--env",
        action="append",
        default=None,
        help="only these envs (repeatable); a run of another env is an error",
    )
    p.add_argument("--no-plots", action="store_true")
    a = p.parse_args(argv)
    try:
        res = report(
            a.paths,
            a.out,
            a.metric,
            a.smooth,
            a.max_steps,
            a.resamples,
            a.seed,
            a.env,
            not a.no_plots,
        )
    except ReportError as e:
        print(f"error: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    print(res["table1"])
    print(res["final"])
    print(f"written to {Path(a.out).absolute()}")


if __name__ == "__main__":
    main()

"""Run-directory outputs: per-epoch CSV (one row per epoch and run), TensorBoard, PNG curve."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from demoppo_jax.loop import ChunkResult

BASE_COLUMNS = ["epoch", "env_steps", "run", "seed", "lfd_ratio"]


def logged_epochs(csv_path: Path) -> dict[int, set[int]]:
    """{run: the epochs of its complete rows} of a metrics.csv."""
    out: dict[int, set[int]] = {}
    with Path(csv_path).open(newline="") as f:
        for row in csv.DictReader(f):
            if _complete(row):
                try:
                    out.setdefault(int(row["run"]), set()).add(int(row["epoch"]))
                except (KeyError, ValueError):
                    continue
    return out


def _complete(row: dict) -> bool:
    """A CSV row with every column present and an integer epoch."""
    if None in row or any(v is None for v in row.values()):  # missing or extra fields
        return False
    try:
        int(row["epoch"])
    except (KeyError, ValueError):
        return False
    return True


class RunLogger:
    def __init__(
        self,
        run_dir: Path,
        seeds: list[int],
        ratios: list[float],
        steps_per_epoch: int,
        tensorboard: bool = True,
        resume_epoch: int | None = None,
        values: list[dict] | None = None,
        method: str = "DemoPPO",
    ):
        """``values``: each run's other swept settings ({"lfd.coef": 0.1}), one CSV column each."""
        self.run_dir = Path(run_dir)
        self.csv_path = self.run_dir / "metrics.csv"
        self.seeds, self.ratios, self.steps_per_epoch = seeds, ratios, steps_per_epoch
        self.values = values or [{} for _ in seeds]
        self.method = method  # the guided runs' name (guidance.label(lfd.method))
        self.fixed = BASE_COLUMNS + list(self.values[0])  # columns that are not metrics
        self.columns: list[str] | None = None
        self.rows: list[dict] = []
        if resume_epoch is not None and self.csv_path.exists():
            # Keep only complete rows covered by the checkpoint we resume from (a kill -9 can
            # leave a half-written last line, and rows newer than the checkpoint are redone).
            with self.csv_path.open(newline="") as f:
                reader = csv.DictReader(f)
                self.columns = reader.fieldnames
                self.rows = [r for r in reader if _complete(r) and int(r["epoch"]) <= resume_epoch]
            self._rewrite()
        self._tb = None
        if tensorboard:
            from tensorboardX import SummaryWriter

            self._tb = [
                SummaryWriter(str(self.run_dir / "tb" / f"run{r}")) for r in range(len(seeds))
            ]

    def _rewrite(self) -> None:
        tmp = self.csv_path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
            w.writeheader()
            w.writerows(self.rows)
        tmp.replace(self.csv_path)

    def log_chunk(self, res: ChunkResult) -> None:
        n_runs, n_ep = next(iter(res.metrics.values())).shape
        first_epoch = res.epoch_end - n_ep
        new_rows = []
        for e in range(n_ep):
            epoch = first_epoch + e + 1
            for r in range(n_runs):
                row = {
                    "epoch": epoch,
                    "env_steps": epoch * self.steps_per_epoch,
                    "run": r,
                    "seed": self.seeds[r],
                    "lfd_ratio": self.ratios[r],
                    **self.values[r],
                }
                row.update({k: float(v[r, e]) for k, v in res.metrics.items()})
                if e == n_ep - 1:
                    row.update({k: float(v[r]) for k, v in res.eval_metrics.items()})
                new_rows.append(row)
        keys = sorted({k for row in new_rows for k in row} - set(self.fixed))
        columns = self.fixed + keys
        if self.columns is None or set(columns) - set(self.columns):
            self.columns = list(dict.fromkeys((self.columns or []) + columns))
            self.rows.extend(new_rows)
            self._rewrite()
        else:
            self.rows.extend(new_rows)
            with self.csv_path.open("a", newline="") as f:
                csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore").writerows(
                    new_rows
                )
        if self._tb is not None:
            for row in new_rows:
                w = self._tb[row["run"]]
                for k, v in row.items():
                    if k not in self.fixed and isinstance(v, float) and math.isfinite(v):
                        w.add_scalar(k, v, row["env_steps"])
            for w in self._tb:
                w.flush()

    def close(self) -> None:
        if self._tb is not None:
            for w in self._tb:
                w.close()

    def method_of(self, r: int) -> str:
        """Run ``r``'s method: PPO (ratio 0; swept LfD values are inert there) or DemoPPO with
        its ratio, plus its other swept settings."""
        ratio, vals = self.ratios[r], dict(self.values[r])
        if "variant" in vals:  # a named variant (config.variants) is its own method
            return str(vals["variant"])
        if ratio == 0:
            vals = {k: v for k, v in vals.items() if not k.startswith("lfd.")}
        name = "PPO" if ratio == 0 else f"{self.method} ratio {ratio:g}"
        return name + "".join(f" {k.split('.', 1)[1]}={v}" for k, v in vals.items())

    def plot(self, path: Path | None = None, title: str = "") -> Path | None:
        """Learning curves vs env steps, training and evaluation return in two panels: per
        method, the mean over its seeds and the band between their lowest and highest."""
        if not self.rows:
            return None
        methods: dict[str, dict[int, int]] = {}  # method -> seed -> its first run
        for r in range(len(self.seeds)):
            methods.setdefault(self.method_of(r), {}).setdefault(self.seeds[r], r)
        panels = []
        for key, name in (("train/episode_return", "training episodes"),
                          ("eval/episode_reward", "deterministic evaluation")):  # fmt: skip
            lines = []
            for i, (label, by_seed) in enumerate(methods.items()):
                runs, curves = list(by_seed.values()), {}
                for r in runs:
                    for row in self.rows:
                        v = row.get(key)
                        if int(row["run"]) == r and v not in (None, "") and math.isfinite(float(v)):
                            curves.setdefault(float(row["env_steps"]), []).append(float(v))
                if not curves:
                    continue
                x = np.array(sorted(curves))
                ys = [np.asarray(curves[k]) for k in x]
                band = None
                if len(runs) > 1:
                    band = (np.array([y.min() for y in ys]), np.array([y.max() for y in ys]))
                mean = np.array([y.mean() for y in ys])
                seeds = f"{len(runs)} seed{'s' if len(runs) > 1 else ''}"
                lines.append(Curve(x, mean, f"{label} ({seeds})", band, f"C{i}"))
            panels.append((name, lines))
        return plot_curves(
            path or self.run_dir / "learning_curve.png",
            panels,
            title=title or self.run_dir.name,
            ylabel="episode return (mean over seeds; band: min-max)",
            figsize=(11, 4.2),
        )


class Curve(NamedTuple):
    """One line of ``plot_curves``: ``y`` against ``x``; ``band`` = (lo, hi) is shaded."""

    x: Sequence[float]
    y: Sequence[float]
    label: str | None = None
    band: tuple[Sequence[float], Sequence[float]] | None = None
    color: str = "C0"


def plot_curves(
    path: Path,
    panels: Sequence[tuple[str, Sequence[Curve]]],
    title: str,
    ylabel: str,
    figsize: tuple[float, float] = (6, 4),
) -> Path:
    """Writes a learning-curve figure (x: env steps), one panel per ``(panel title, curves)``
    side by side; the first panel carries ``ylabel`` and the legend of its labelled curves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=figsize, sharex=True, squeeze=False)
    axes = axes[0]
    for ax, (name, curves) in zip(axes, panels):
        for c in curves:
            ax.plot(c.x, c.y, color=c.color, lw=1.4, label=c.label)
            if c.band is not None:
                ax.fill_between(c.x, *c.band, color=c.color, alpha=0.2, lw=0)
        if name:
            ax.set_title(name, fontsize=10)
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(ylabel)
    if any(c.label for c in panels[0][1]):
        axes[0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

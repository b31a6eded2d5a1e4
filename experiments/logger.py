"""Run-directory outputs: per-epoch CSV (one row per epoch and run), TensorBoard, PNG curve."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from demoppo_jax.loop import ChunkResult

BASE_COLUMNS = ["epoch", "env_steps", "run", "seed", "lfd_ratio"]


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
    ):
        """``values``: each run's other swept settings ({"lfd.coef": 0.1}), one CSV column each."""
        self.run_dir = Path(run_dir)
        self.csv_path = self.run_dir / "metrics.csv"
        self.seeds, self.ratios, self.steps_per_epoch = seeds, ratios, steps_per_epoch
        self.values = values or [{} for _ in seeds]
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

    def plot(self, path: Path | None = None) -> Path | None:
        """Learning curves (eval and train return vs env steps), one line per run."""
        if not self.rows:
            return None
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        path = path or self.run_dir / "learning_curve.png"
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for r in range(len(self.seeds)):
            rows = [row for row in self.rows if int(row["run"]) == r]
            for key, style in (("eval/episode_reward", "-"), ("train/episode_return", ":")):
                pts = [
                    (float(row["env_steps"]), float(row[key]))
                    for row in rows
                    if row.get(key) not in (None, "") and math.isfinite(float(row[key]))
                ]
                if pts:
                    x, y = np.asarray(pts).T
                    label = f"{key.split('/')[0]} seed {self.seeds[r]} ratio {self.ratios[r]:g}"
                    label += "".join(f" {k}={v}" for k, v in self.values[r].items())
                    ax.plot(x, y, style, label=label)
        ax.set_xlabel("env steps")
        ax.set_ylabel("episode return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path

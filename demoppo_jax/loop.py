"""The thin host loop between compiled chunks: eval, metrics, checkpoints, NaN guard.

No file I/O here: callers pass ``on_chunk`` (logging) and ``checkpoint_fn`` callbacks.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import jax
import numpy as np

# Causal order within an epoch (rollout -> loss -> update): the first failing key is the cause.
HEALTH_KEYS = ("health/finite_obs", "health/finite_loss", "health/finite_params")
_QUANTITY = {"health/finite_obs": "observations", "health/finite_loss": "loss",
             "health/finite_params": "parameters"}  # fmt: skip
EVAL_SEED = (
    12345  # eval keys are fold_in(PRNGKey(EVAL_SEED + seed), chunk): eval never perturbs training
)


class NonFiniteError(RuntimeError):
    """A run produced a non-finite parameter, loss or observation.

    ``epoch`` is 1-based; ``run`` indexes the vmapped runs (seed-major: seeds x LfD ratios);
    ``quantity`` is the health key that failed first (in ``HEALTH_KEYS`` order).
    """

    def __init__(self, epoch: int, run: int, quantity: str, seed: int | None = None,
                 lfd_ratio: float | None = None):  # fmt: skip
        self.epoch, self.run, self.quantity = epoch, run, quantity
        self.seed, self.lfd_ratio = seed, lfd_ratio
        who = f"run {run}"
        if seed is not None:
            who += f" (seed {seed}, lfd ratio {lfd_ratio:g})"
        super().__init__(
            f"non-finite {_QUANTITY.get(quantity, quantity)} ({quantity}) at epoch {epoch} in "
            f"{who}; training stopped before this chunk was logged or checkpointed"
        )


@dataclasses.dataclass
class ChunkResult:
    chunk: int  # chunk index (0-based)
    epoch_end: int  # epochs completed after this chunk
    env_steps: int  # env steps per run after this chunk
    metrics: dict[str, np.ndarray]  # key -> [runs, chunk_epochs]
    eval_metrics: dict[str, np.ndarray]  # key -> [runs] (empty when eval is off)
    seconds: float


def first_nonfinite(
    metrics: dict[str, np.ndarray], epoch0: int, config=None
) -> NonFiniteError | None:
    """The earliest (epoch, run, quantity) whose health flag is 0, if any.

    With ``config`` (a ``TrainConfig``) the error also names the run's seed and LfD ratio.
    """
    for e in range(next(iter(metrics.values())).shape[1]):
        for key in HEALTH_KEYS:
            bad = np.flatnonzero(metrics[key][:, e] < 0.5)
            if bad.size:
                run = int(bad[0])
                if config is None:
                    return NonFiniteError(epoch0 + e + 1, run, key)
                ratio = float(config.ratios[run % len(config.grid)])
                return NonFiniteError(epoch0 + e + 1, run, key, config.run_seed(run), ratio)
    return None


def run_chunks(
    trainer,
    state,
    *,
    start_chunk: int = 0,
    num_chunks: int | None = None,
    on_chunk: Callable[[ChunkResult, Any], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> tuple[Any, list[ChunkResult]]:
    """Runs chunks ``start_chunk .. num_chunks-1``; returns (state, results).

    NaN policy: the first non-finite observation, loss or parameter in ANY run stops the whole
    job with ``NonFiniteError`` (naming epoch, run, seed and quantity). ``on_chunk`` is NOT
    called for the bad chunk, so every run's metrics and the caller's last checkpoint stay at
    the last good chunk; the healthy runs are not continued alone (their results so far are
    kept intact, and resuming after a fix continues every run from the last good checkpoint).
    The eval program compiles in a thread beside the first chunk (``evaluate.compile_ahead``).
    """
    import time

    cfg = trainer.config
    total = cfg.num_epochs // cfg.chunk_epochs if num_chunks is None else num_chunks
    results = []
    eval_key = jax.random.PRNGKey(EVAL_SEED + cfg.seed)
    ahead = None  # the eval program, compiled in a thread beside the first chunk (or earlier)
    if cfg.num_eval_envs > 0 and start_chunk < total and hasattr(trainer.evaluate, "compile_ahead"):
        ahead = trainer.evaluate.compile_ahead(state)
    try:
        for c in range(start_chunk, total):
            t0 = time.perf_counter()
            new_state, m = trainer.chunk(state, trainer.demos)
            m = jax.device_get(m)
            err = first_nonfinite(m, c * cfg.chunk_epochs, cfg)
            if err is not None:
                raise err
            ev = {}
            if cfg.num_eval_envs > 0:
                ev = jax.device_get(trainer.evaluate(new_state, jax.random.fold_in(eval_key, c)))
            state = new_state
            epoch_end = (c + 1) * cfg.chunk_epochs
            res = ChunkResult(
                c, epoch_end, epoch_end * cfg.steps_per_epoch, m, ev, time.perf_counter() - t0
            )
            results.append(res)
            if on_chunk is not None:
                on_chunk(res, state)
            if should_stop is not None and should_stop():
                break
    finally:
        if ahead is not None:  # no compiling thread outlives the loop (an error in chunk 0)
            ahead.join()
    return state, results

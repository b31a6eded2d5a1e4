"""Statistics for comparing methods over seeds, from the ``rliable`` package (Agarwal et al.
2021, "Deep RL at the edge of the statistical precipice"): the interquartile mean (IQM) with
stratified-bootstrap intervals, the probability of improvement P(X > Y) with its interval, and
performance profiles.

rliable 1.0.8 (its last release) pins ``arch==5.3.0``, which has no wheel for today's Python and
NumPy, and passes ``random_state=`` where ``arch`` >= 5 takes ``seed=``: install it with
``pip install --no-deps rliable==1.0.8`` beside the ``stats`` extra (a newer ``arch``), and
``_rliable()`` maps the one renamed keyword. Nothing here re-implements rliable's estimators.
"""

from __future__ import annotations

import functools
import inspect

import numpy as np

INSTALL = 'pip install -e ".[stats]" && pip install --no-deps rliable==1.0.8'


class StatsUnavailable(RuntimeError):
    """rliable (or arch) is not installed."""


@functools.cache
def _rliable():
    """rliable's ``library`` and ``metrics`` modules, ``arch``'s bootstraps made to take the
    ``random_state=`` keyword rliable passes (renamed ``seed=`` in arch 5)."""
    try:
        import arch.bootstrap as ab
        from rliable import library, metrics
    except ImportError as e:
        raise StatsUnavailable(
            f"rliable is not installed ({e}); install it with: {INSTALL}"
        ) from None
    for base in (ab.IIDBootstrap, ab.IndependentSamplesBootstrap):
        if "random_state" in inspect.signature(base.__init__).parameters:
            continue
        init = base.__init__

        def patched(self, *args, random_state=None, seed=None, _init=init, **kwargs):
            _init(self, *args, seed=random_state if seed is None else seed, **kwargs)

        base.__init__ = patched
    return library, metrics


def iqm(scores: dict[str, np.ndarray], reps: int = 5000, seed: int = 0):
    """{name: [runs, tasks]} -> {name: (IQM, low, high)}: the interquartile mean over every run
    and task, with its 95 % stratified-bootstrap interval (runs resampled within each task)."""
    library, metrics = _rliable()
    np.random.seed(seed)  # rliable draws its resamples from NumPy's global generator

    def agg(x):
        return np.array([metrics.aggregate_iqm(x)])

    point, ci = library.get_interval_estimates(
        {k: np.asarray(v, float) for k, v in scores.items()}, agg, reps=reps,
        random_state=np.random.RandomState(seed),
    )  # fmt: skip
    return {k: (float(point[k][0]), float(ci[k][0, 0]), float(ci[k][1, 0])) for k in scores}


def probability_of_improvement(pairs: dict[str, tuple[np.ndarray, np.ndarray]],
                               reps: int = 5000, seed: int = 0):  # fmt: skip
    """{name: (X [runs, tasks], Y [runs, tasks])} -> {name: (P(X > Y), low, high)}: the chance
    that a run of X beats a run of Y (Mann-Whitney U / (n m), averaged over tasks; ties count
    1/2), with its 95 % stratified-bootstrap interval (X and Y resampled independently)."""
    library, metrics = _rliable()
    np.random.seed(seed)
    data = {k: (np.asarray(x, float), np.asarray(y, float)) for k, (x, y) in pairs.items()}
    point, ci = library.get_interval_estimates(
        data, metrics.probability_of_improvement, reps=reps,
        random_state=np.random.RandomState(seed),
    )  # fmt: skip
    return {k: (float(np.ravel(point[k])[0]), *map(float, np.ravel(ci[k])[:2])) for k in pairs}


def performance_profile(scores: dict[str, np.ndarray], taus: np.ndarray, reps: int = 2000,
                        seed: int = 0):  # fmt: skip
    """{name: [runs, tasks]} -> {name: (profile [taus], low [taus], high [taus])}: the share of
    runs scoring above each tau, with its 95 % stratified-bootstrap band."""
    library, _ = _rliable()
    np.random.seed(seed)
    prof, cis = library.create_performance_profile(
        {k: np.asarray(v, float) for k, v in scores.items()}, taus, reps=reps
    )
    return {k: (np.asarray(prof[k]), np.asarray(cis[k][0]), np.asarray(cis[k][1])) for k in scores}

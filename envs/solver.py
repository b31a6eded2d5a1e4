"""The MJX constraint-solver budget as env overrides (``solver_iterations``, ``ls_iterations``).

Under ``vmap`` the solver's loops run until the slowest env of the batch converges, so a cap
bounds the step time of large batches (BENCHMARKS.md); ``None`` keeps the model's own value.
"""

from __future__ import annotations

from typing import Any

SOLVER_KEYS = {"solver_iterations": "opt.iterations", "ls_iterations": "opt.ls_iterations"}


def pop_solver_budget(name: str, cfg: dict[str, Any]) -> dict[str, int]:
    """Remove the solver keys from ``cfg``; return the set ones as ``sys.tree_replace`` paths,
    after checking each is an integer >= 1 or None."""
    budget = {}
    for key, path in SOLVER_KEYS.items():
        value = cfg.pop(key, None)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name}: {key} must be an integer >= 1 or null, got {value!r}")
        budget[path] = value
    return budget


def apply_solver_budget(sys: Any, budget: dict[str, int]) -> Any:
    """``sys`` with the budget of ``pop_solver_budget`` applied (unchanged when empty)."""
    return sys.tree_replace(budget) if budget else sys

"""Behaviour is pinned: 3-chunk hopper runs of every method (tests/golden/cases.py) must log the
metrics they logged when tests/golden/*.csv was written (tests/golden/make_golden.py), bit for
bit on the CPU. A change that is meant to alter a method's numbers rewrites its file, and says
why in its commit."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from tests.golden.cases import CASES, run_case

GOLDEN = Path(__file__).parent / "golden"
# wall-clock and bookkeeping columns, not behaviour
SKIP = ("perf/", "time/")


def _read(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("name", list(CASES))
def test_metrics_match_golden(name, tmp_path):
    want = _read(GOLDEN / f"{name}.csv")
    got = run_case(name, tmp_path / name)
    assert len(got) == len(want)
    for w, g in zip(want, got):
        keys = [k for k in w if not k.startswith(SKIP)]
        assert sorted(k for k in g if not k.startswith(SKIP)) == sorted(keys)
        diff = {k: (w[k], g[k]) for k in keys if w[k] != g[k]}
        assert not diff, f"{name} epoch {w['epoch']}: {diff}"

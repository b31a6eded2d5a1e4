"""Writes the golden metrics of ``test_golden.py``: 3-chunk hopper runs of every method at tiny
sizes (seed 0), with the trainer as it was when the file was made.

    python tests/golden/make_golden.py        # rewrites tests/golden/<name>.csv
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent.parent))

import tests.conftest  # noqa: E402, F401 - the suite's XLA flags, set before any backend starts
from tests.golden.cases import CASES, run_case  # noqa: E402

if __name__ == "__main__":
    names = sys.argv[1:] or list(CASES)
    for name in names:
        d = Path(tempfile.mkdtemp()) / name
        rows = run_case(name, d)
        shutil.copy(d / "metrics.csv", HERE / f"{name}.csv")
        print(name, len(rows), "rows")

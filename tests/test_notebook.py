"""Runs the notebooks (``01_quickstart``, ``04_results``, ``05_library``) top to bottom.

No nbformat / nbclient: the .ipynb JSON is parsed with ``json`` and every code cell is
``exec``'d in order in one shared namespace (shell / magic lines starting with ``!`` or ``%``
are skipped), with matplotlib's non-interactive Agg backend and a temporary working directory
(the notebook writes its demos and checkpoints under ``./quickstart_out``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import matplotlib
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "notebooks" / "05_library.ipynb"
RESULTS_NOTEBOOK = ROOT / "notebooks" / "04_results.ipynb"
QUICKSTART_01 = ROOT / "notebooks" / "01_quickstart.ipynb"


def _load(path: Path = NOTEBOOK) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def _code_cells(nb: dict) -> list[str]:
    """Code-cell sources without shell (``!``) and magic (``%``) lines."""
    out = []
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        src = cell["source"]
        src = "".join(src) if isinstance(src, list) else src
        keep = [ln for ln in src.splitlines() if not ln.lstrip().startswith(("!", "%"))]
        out.append("\n".join(keep) + "\n")
    return out


def _check_valid_and_clean(nb: dict, name: str) -> None:
    assert nb["nbformat"] == 4
    assert nb["metadata"]["kernelspec"]["language"] == "python"
    cells = nb["cells"]
    assert cells[0]["cell_type"] == "markdown"
    for i, cell in enumerate(cells):
        assert cell["cell_type"] in ("markdown", "code"), i
        if cell["cell_type"] == "code":
            assert cell.get("outputs") == [], f"cell {i} has stored outputs"
    for i, src in enumerate(_code_cells(nb)):
        compile(src, f"{name}[code cell {i}]", "exec")  # SyntaxError names the cell


def run_notebook(path: Path, tmp_path: Path, monkeypatch, smoke: bool = False) -> dict:
    """Executes ``path``'s code cells in order in one namespace (Agg backend, working directory
    ``tmp_path``, ``DEMOPPO_REPO`` = this checkout, ``DEMOPPO_SMOKE=1`` when ``smoke``) and
    returns the namespace. ``MUJOCO_GL``, which a notebook may set, is restored afterwards."""
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("DEMOPPO_REPO", str(ROOT))
    if smoke:
        monkeypatch.setenv("DEMOPPO_SMOKE", "1")
    if "MUJOCO_GL" in os.environ:
        monkeypatch.setenv("MUJOCO_GL", os.environ["MUJOCO_GL"])
    else:
        monkeypatch.delenv("MUJOCO_GL", raising=False)
    ns: dict = {"__name__": "__main__"}
    try:
        for i, src in enumerate(_code_cells(_load(path))):
            exec(compile(src, f"{path.name}[code cell {i}]", "exec"), ns)
    finally:
        plt.close("all")
    return ns


def test_notebook_is_valid_and_clean():
    nb = _load()
    _check_valid_and_clean(nb, NOTEBOOK.name)
    text = json.dumps(nb)
    for api in ("envs.names()", "jax.jit(jax.vmap(trainer.train))(keys)", "run_chunks(",
                "record_episodes(", "from_arrays(", "frames_from_dataset(", "lfd_sweep=",
                "Checkpointer(", "load_policy("):  # fmt: skip
        assert api in text, api


@pytest.mark.timeout(180, method="thread")  # "thread": a hang inside XLA fails, not stalls
def test_notebook_runs_top_to_bottom(tmp_path, monkeypatch):
    ns = run_notebook(NOTEBOOK, tmp_path, monkeypatch)

    cfg = ns["config"]
    # Section 3: both training paths ran for every epoch and every seed, and learned something.
    ret = ns["ppo_metrics"]["train/episode_return"]
    assert ret.shape == (cfg.seeds, cfg.num_epochs)
    assert np.all(np.isfinite(ret))
    eval_curve = ns["eval_curve"]
    assert eval_curve.shape == (1 + cfg.num_epochs // cfg.chunk_epochs, cfg.seeds)
    assert eval_curve[-1].mean() > eval_curve[0].mean() + 0.5  # probe_reach: 6.3 -> 8 optimum
    # Section 4: the dataset round-tripped and the LfD metrics are in range.
    ds = ns["dataset"]
    assert ds.num_episodes == 64 and ds.env == "probe_reach"
    assert ns["demo_path"].is_file()
    frac = ns["lfd_metrics"]["lfd/selected_frac"]
    stop = ns["lfd_config"].lfd.stop_epoch
    assert frac.shape == (cfg.seeds, cfg.num_epochs)
    assert np.all((frac >= 0) & (frac <= 1)) and frac[:, :stop].mean() > 0
    assert np.all(ns["lfd_metrics"]["lfd/obs_inertia"] >= 0)
    # Section 5: one program, seeds x ratios runs.
    sweep = ns["sweep_config"]
    assert ns["sweep_return"].shape == (sweep.seeds, 3, cfg.num_epochs)
    assert np.all(np.isfinite(ns["sweep_return"]))
    # Section 6: the checkpoint exists and the loaded policy is the trained one.
    assert (tmp_path / "quickstart_out" / "ppo_run" / "checkpoints").is_dir()
    assert ns["same"]


def test_results_notebook_draws_table1_from_the_committed_runs(tmp_path, monkeypatch):
    nb = _load(RESULTS_NOTEBOOK)
    _check_valid_and_clean(nb, RESULTS_NOTEBOOK.name)
    ns = run_notebook(RESULTS_NOTEBOOK, tmp_path, monkeypatch)
    assert sorted(ns["curves"]) == ["ant", "hopper", "humanoid", "swimmer"]
    # the calibrated DemoPPO and eq. 5 in every env; x the four levels
    assert len(ns["rows"]) == (4 + 4) * 4
    assert (tmp_path / "results_out" / "table1.md").is_file()
    assert "IQM" in ns["tables"]["final"]


@pytest.mark.timeout(400, method="thread")
def test_quickstart_01_trains_ppo_and_demoppo_on_hopper(tmp_path, monkeypatch):
    nb = _load(QUICKSTART_01)
    _check_valid_and_clean(nb, QUICKSTART_01.name)
    ns = run_notebook(QUICKSTART_01, tmp_path, monkeypatch, smoke=True)  # 2 epochs, 1 seed
    cfg = ns["config"]
    assert cfg.env == "hopper" and cfg.ratios == (0.0, 0.4) and cfg.num_runs == 2
    assert ns["dataset"].num_episodes == 40 and ns["expert_return"] > 2500  # the shipped SAC demos
    assert ns["train_return"].shape == (2, cfg.num_epochs)
    assert ns["eval_return"].shape == (cfg.num_epochs // cfg.epochs_per_chunk, 2)
    assert np.all(np.isfinite(ns["eval_return"]))
    assert sorted(ns["final"]) == ["DemoPPO (ratio 0.4)", "PPO"]
    frame = ns["frame"]  # None where no OpenGL context can be made
    assert frame is None or (frame.shape == (240, 320, 3) and frame.std() > 0)

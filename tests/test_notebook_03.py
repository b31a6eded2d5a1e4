"""Runs ``notebooks/03_robots.ipynb`` (InMoov and JAKA) top to bottom in its smoke mode.

Executed like the other notebooks (``test_notebook.py``: code cells ``exec``'d in one namespace,
``!`` / ``%`` lines skipped, Agg backend, a temporary working directory), with
``DEMOPPO_SMOKE=1``: tiny training, a short JAKA episode, small frames. Rendering is checked only
where an OpenGL context exists (the notebook prints "no renderer: ..." and goes on otherwise).
MuJoCo picks its GL backend when first imported, which conftest.py does before the notebook can
set ``MUJOCO_GL``: on a headless machine run ``MUJOCO_GL=egl pytest ...`` to check the frames.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_notebook import _check_valid_and_clean, _load, run_notebook

from demoppo_jax.envs.inmoov import constants as inmoov_c
from demoppo_jax.envs.jaka import constants as jaka_c

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "notebooks" / "03_robots.ipynb"
# JakaPressButton's reward terms (envs/jaka/press_button.py: reward_terms), sorted
JAKA_TERMS = sorted(f"reward_{t}" for t in ("dist", "obstacle", "contact", "clearance", "press"))


def test_robots_notebook_is_valid_and_clean():
    nb = _load(NOTEBOOK)
    _check_valid_and_clean(nb, NOTEBOOK.name)
    assert all(c.get("execution_count") is None for c in nb["cells"] if c["cell_type"] == "code")
    text = "".join("".join(c["source"]) for c in nb["cells"])
    apis = ("rendering.render(", "rendering.posed(", "make_train(", "train_runs()",
            "scripted_expert(", "jax.lax.scan(", 'os.environ.get("DEMOPPO_SMOKE")')  # fmt: skip
    for api in apis:
        assert api in text, api


@pytest.mark.timeout(240, method="thread")  # "thread": a hang inside XLA fails, not stalls
def test_robots_notebook_runs_top_to_bottom(tmp_path, monkeypatch):
    ns = run_notebook(NOTEBOOK, tmp_path, monkeypatch, smoke=True)
    assert ns["SMOKE"] and ns["ROOT"] == ROOT

    # Section 2: the joint layout, from the models the envs simulate.
    inmoov, jaka = ns["inmoov"], ns["jaka"]
    rows = ns["inmoov_rows"]
    assert len(rows) == inmoov.mj_model.nu == inmoov.action_size == 53  # ROBOTS.md: 53 revolute
    assert [r["joint"] for r in rows] == list(inmoov_c.JOINT_NAMES)
    assert {r["group"] for r in rows} == {"torso", "head", "right arm", "right hand", "left arm",
                                          "left hand"}  # fmt: skip
    assert all(r["range"] == r["ctrlrange"] and r["range"][0] < r["range"][1] for r in rows)
    assert inmoov.observation_size == 2 * 53 + 3
    jrows = ns["jaka_rows"]
    assert [r["joint"] for r in jrows] == list(jaka_c.JOINTS)
    assert [r["actuator"] for r in jrows] == list(jaka_c.ACTUATORS)
    np.testing.assert_allclose([r["range"] for r in jrows], jaka_c.JOINT_RANGES, atol=1e-6)
    assert all(r["axis"] == "+z" for r in jrows)  # ROBOTS.md: every axis is the local z
    assert (jaka.observation_size, jaka.action_size) == (32, 3)  # cartesian tool motion

    # Section 3: PPO on InMoov, every seed and every epoch, episodes finished each epoch.
    cfg = ns["train_config"]
    ret = ns["train_return"]
    assert (cfg.num_runs, cfg.num_epochs) == (2, 3)
    assert ret.shape == (cfg.num_runs, cfg.num_epochs) and np.all(np.isfinite(ret))
    # reward per step -|tip - tomato| (+0.1 within 0.1 m): far from the tomato, the return is
    # negative and above -(2 m) x episode length
    assert np.all(ret < 0) and np.all(ret > -2.0 * cfg.episode_length)
    assert np.all(np.isfinite(ns["train_metrics"]["train/reward_mean"]))

    # Section 4: the JAKA scripted episode and its reward terms.
    n = ns["EPISODE_STEPS"]
    assert n == 500
    assert ns["terms"] == JAKA_TERMS
    plotted = ns["plotted"]
    assert set(JAKA_TERMS) <= set(plotted)
    for k, v in plotted.items():
        assert v.shape == (n,) and np.all(np.isfinite(v)), k
    # the env's reward is the sum of its reward_* terms (press_button.JakaPressButton._observe)
    total = sum(plotted[k] for k in JAKA_TERMS)
    np.testing.assert_allclose(total, plotted["reward"], rtol=1e-5, atol=1e-4)
    ep = ns["episode"]
    cfg_jaka = ns["envs"].default_config("jaka")
    assert set(np.unique(ep["pressed"])) <= {0.0, 1.0}
    assert np.all(ep["contacts"] >= 0) and np.all(ep["contacts"] == np.round(ep["contacts"]))
    np.testing.assert_allclose(ep["reward_press"], cfg_jaka["press_bonus"] * ep["pressed"])
    np.testing.assert_allclose(ep["reward_contact"], -cfg_jaka["contact_weight"] * ep["contacts"])
    assert np.all(ep["reward_obstacle"] < 0) and np.all(ep["reward_clearance"] <= 0)
    assert np.all(ep["dist"] > 0) and np.all(ep["obstacle_dist"] > 0)
    # the demonstrator moves the tool at most cartesian_step (0.01 m) per step, so the tool-button
    # distance changes by little more than that (servo lag) from one step to the next
    assert np.abs(np.diff(ep["dist"])).max() < 0.05

    # Section 1 and 4's frames: only with an OpenGL context.
    if not ns["RENDER_ERROR"]:
        views = ns["views"]
        assert len(views) == 4
        for frames in (list(views.values()), ns["episode_frames"]):
            for img in frames:
                assert img.shape == (ns["IMG_H"], ns["IMG_W"], 3) and img.dtype == np.uint8
                assert img.std() > 1.0  # not a blank frame
        assert len(ns["episode_frames"]) == 4
        assert not np.array_equal(ns["episode_frames"][0], ns["episode_frames"][-1])
    else:
        assert ns["episode_frames"] == []

"""Runs ``notebooks/02_demonstrations.ipynb`` top to bottom in its smoke size, as a reader would.

The same harness as ``test_notebook.py`` (code cells ``exec``'d in order in one namespace,
``!`` / ``%`` lines skipped, matplotlib's Agg backend, a temporary working directory), with
``DEMOPPO_SMOKE=1``: two short expert episodes and a small untrained batch E.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_notebook import _check_valid_and_clean, _load, run_notebook

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "notebooks" / "02_demonstrations.ipynb"


def test_demonstrations_notebook_is_valid_and_clean():
    nb = _load(NOTEBOOK)
    _check_valid_and_clean(nb, NOTEBOOK.name)
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            assert cell["execution_count"] is None
    text = "".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    for api in ("load_policy(", "record_episodes(", "from_arrays(", "demos.save(", "demos.load(",
                "demos.summary(", "select_dp(", 'DEMOPPO_SMOKE") == "1"'):  # fmt: skip
        assert api in text, api
    assert "import envs" not in text and "import experiments" not in text


@pytest.mark.timeout(240, method="thread")  # "thread": a hang inside XLA fails, not stalls
def test_demonstrations_notebook_runs_top_to_bottom(tmp_path, monkeypatch):
    ns = run_notebook(NOTEBOOK, tmp_path, monkeypatch, smoke=True)
    assert ns["SMOKE"] and ns["ENV"] == "hopper"

    # Section 3: the recorded dataset round-tripped with the parameter's episode count.
    ds, summary = ns["dataset"], ns["summary"]
    assert ns["demo_path"] == Path("demos_out") / "hopper_expert.npz"
    assert (tmp_path / ns["demo_path"]).is_file()
    assert ds.num_episodes == summary["num_episodes"] == ns["EPISODES"] == 2
    assert ds.env == "hopper" and summary["episode_length_max"] <= ns["EPISODE_LENGTH"]
    expert_returns = np.asarray(ds.meta["episode_returns"])
    assert expert_returns.shape == (2,) and np.all(np.isfinite(expert_returns))
    # Section 4: E from the untrained policy; the expert's return is far above it (same limit).
    untrained = np.asarray(ns["untrained_returns"])
    assert untrained.shape == (ns["E_EPISODES"],) and np.all(np.isfinite(untrained))
    assert expert_returns.mean() > 3 * untrained.mean() and expert_returns.mean() > 150
    n_e = ns["e_obs"].shape[0]
    assert ns["e_action"].shape == (n_e, ds.action_size) and n_e >= ns["NUM_CLUSTERS"]

    # Section 5: what the trainer's own method selects on this batch with the same key.
    sel, lfd = ns["sel"], ns["lfd"]
    active, dp_mask = ns["active"], ns["dp_mask"]
    assert active.sum() == np.floor(ns["RATIO"] * n_e) and sel.num_points == n_e
    assert not np.any(dp_mask & ~active)  # only active frames can be in D_p
    from demoppo_jax.guidance.base import EpochContext
    from demoppo_jax.guidance.kmeans import KMeansGuidance, nearest_distance

    method = KMeansGuidance(lfd, ns["net"], ns["capacity"])
    ctx = EpochContext(
        key=ns["sel_key"], epoch=jnp.int32(0), ratio=jnp.float32(ns["RATIO"]), e_obs=ns["e_obs"],
        e_action=ns["e_action"], e_advantage=jnp.zeros(n_e), e_td=jnp.zeros(n_e),
        policy_params=ns["policy_params"], value_params=None, normalizer=ns["normalizer"],
        demos=ns["frames"], gamma=0.99, reward_scaling=1.0,
    )  # fmt: skip
    aux, metrics = jax.jit(method.batch)(ctx)
    np.testing.assert_array_equal(np.asarray(aux.mask) > 0, dp_mask)
    assert float(metrics["lfd/selected_frac"]) == pytest.approx(dp_mask.sum() / active.sum())
    # The plot: every sampled frame drawn once, D_p as its own scatter.
    assert ns["dp_points"].get_offsets().shape[0] == dp_mask.sum()
    assert ns["rejected_points"].get_offsets().shape[0] == active.sum() - dp_mask.sum()
    assert ns["demo_2d"].shape == (active.sum(), 2)

    # Section 6: the sweep. The fraction is in [0, 1] and non-decreasing in q; at most each
    # criterion's own pass rate. q = 1.0 does NOT promise 1.0 (demo frames are not E's frames):
    # it makes H exactly the largest of E's own distances, so D_p = the active frames no farther
    # than E's farthest frame on both distances.
    frac = ns["frac"]
    assert frac.shape == (len(ns["THRESHOLDS"]),) and ns["THRESHOLDS"][-1] == 1.0
    assert np.all((frac >= 0) & (frac <= 1)) and np.all(np.diff(frac) >= 0)
    assert np.all(frac <= ns["frac_obs"] + 1e-9) and np.all(frac <= ns["frac_act"] + 1e-9)
    top = ns["sweep"][-1]
    own_obs = nearest_distance(top.obs_points, top.obs_kmeans.centroids)
    own_act = nearest_distance(top.act_points, top.act_kmeans.centroids)
    assert float(top.obs_threshold) == pytest.approx(float(own_obs.max()), rel=1e-6)
    assert float(top.act_threshold) == pytest.approx(float(own_act.max()), rel=1e-6)
    within = (np.asarray(top.dist_obs) <= np.asarray(top.obs_threshold)) & (
        np.asarray(top.dist_act) <= np.asarray(top.act_threshold)
    )
    np.testing.assert_array_equal(np.asarray(top.mask) > 0, within & active)
    assert frac[-1] == pytest.approx((within & active).sum() / active.sum())
    assert frac[ns["THRESHOLDS"].index(ns["THRESHOLD"])] == pytest.approx(
        dp_mask.sum() / active.sum()
    )
    for name in ("demos.png", "selection.png", "threshold.png"):
        assert (tmp_path / "demos_out" / name).is_file(), name

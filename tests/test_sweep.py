"""Sweeps of any traced setting as one vmapped program (``TrainConfig.sweep``)."""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest

from demoppo_jax.config import SWEEPABLE, ConfigError, LfDConfig, PPOConfig, TrainConfig
from demoppo_jax.train import make_train

PPO = PPOConfig(num_envs=4, unroll_length=8, update_epochs=3, policy_hidden=(8,), value_hidden=(8,))
BASE = TrainConfig(
    env="probe_reach",
    total_steps=3 * PPO.batch_size,  # 3 epochs, one chunk
    epochs_per_chunk=3,
    num_eval_envs=0,
    ppo=PPO,
    lfd=LfDConfig(ratio=0.3, num_clusters=3, kmeans_iters=5, schedule="exponential"),
)
# a 2 x 2 grid of two categorical settings, and every other sweepable setting at one
# non-default value: traced in the grid, static in the solo runs (each value changes the result)
GRID = (("lfd.term", ("clipped", "separate")), ("lfd.advantage", ("constant", "td_positive")))
ONE = {
    "lfd.ratio": 0.4, "lfd.threshold": 0.7, "lfd.coef": 0.5, "lfd.stop_epoch": 2,
    "ppo.policy_lr": 1e-2,
    "lfd.decay": 0.5, "lfd.advantage_constant": 2.0,
    "lfd.action_limit": 0.3, "ppo.value_lr": 2e-3, "ppo.gamma": 0.95, "ppo.gae_lambda": 0.9,
    "ppo.clip_eps": 0.02, "ppo.target_kl": 0.001, "ppo.entropy_coef": 0.01,
    "ppo.reward_scaling": 0.5,
}  # fmt: skip


def _train(trainer):
    state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    return trainer.chunk(state, trainer.demos)


@pytest.fixture(scope="module")
def swept(reach_demos):
    # every sweepable setting of the kmeans method (dapg's: tests/test_guidance.py)
    # (lfd.selection: tests/test_variants.py)
    dapg = {"lfd.dapg_lambda0", "lfd.dapg_lambda1", "lfd.selection"}
    assert set(ONE) | {k for k, _ in GRID} == set(SWEEPABLE) - dapg
    cfg = dataclasses.replace(BASE, seeds=2, sweep=GRID + tuple((k, (v,)) for k, v in ONE.items()))
    trainer = make_train(cfg, demos=reach_demos)
    state, metrics = _train(trainer)
    return trainer, state, jax.device_get(metrics)


def test_grid_order_and_run_values():
    cfg = dataclasses.replace(BASE, seeds=2, sweep=GRID)
    assert cfg.num_runs == 8
    assert [cfg.run_values(r) for r in range(4)] == [
        {"lfd.term": "clipped", "lfd.advantage": "constant"},
        {"lfd.term": "clipped", "lfd.advantage": "td_positive"},
        {"lfd.term": "separate", "lfd.advantage": "constant"},
        {"lfd.term": "separate", "lfd.advantage": "td_positive"},
    ]
    assert cfg.run_values(5) == cfg.run_values(1)  # seed-major
    trainer = make_train(dataclasses.replace(cfg, lfd=dataclasses.replace(cfg.lfd, ratio=0.0)))
    hp = trainer.run_hparams()
    np.testing.assert_array_equal(hp["lfd.term"], [1, 1, 2, 2] * 2)  # index into TERMS
    np.testing.assert_array_equal(hp["lfd.advantage"], [2, 1] * 4)  # index into ADVANTAGES
    np.testing.assert_array_equal(trainer.run_keys()[4], jax.random.PRNGKey(1))


def test_grid_equals_the_runs_trained_apart(swept, reach_demos):
    """Each grid point of the one program == that setting trained alone (static values)."""
    trainer, state, metrics = swept
    assert trainer.chunk._cache_size() == 1
    n = len(trainer.config.grid)
    for r in (0, 3, 5, 6):  # every value of each swept key, both seeds
        solo_cfg = dataclasses.replace(trainer.config.at(trainer.config.run_values(r)), seed=r // n)
        solo = make_train(solo_cfg, demos=reach_demos)
        s1, m1 = jax.device_get(_train(solo))
        for k, v in m1.items():
            np.testing.assert_allclose(metrics[k][r], v[0], rtol=2e-5, atol=1e-6, err_msg=k)
        jax.tree.map(
            lambda a, b, r=r: np.testing.assert_allclose(a[r], b[0], rtol=2e-5, atol=1e-6),
            state.policy_params,
            s1.policy_params,
        )
    # the settings took effect: ratio 0.4 x decay 0.5 per epoch, off from epoch 2; separate
    # steps only in the 'separate' runs; constant advantage 2
    np.testing.assert_allclose(metrics["lfd/ratio"], [[0.4, 0.2, 0.0]] * 8, rtol=1e-6)
    dp_adv = metrics["lfd/dp_advantage"][:, 0]
    np.testing.assert_allclose(
        dp_adv[[0, 2, 4, 6]][metrics["lfd/selected"][[0, 2, 4, 6], 0] > 0], 2.0
    )
    sep = metrics["lfd/separate_updates"][:, 0]
    assert np.all(sep[[0, 1, 4, 5]] == 0) and np.all(sep[[2, 3, 6, 7]] > 0)


def test_unsweepable_and_bad_values_are_refused_before_compiling():
    for key in ("lfd.num_clusters", "ppo.num_envs", "ppo.max_grad_norm"):
        with pytest.raises(ConfigError, match=rf"sweep\.{key} cannot be swept.*lfd\.coef"):
            dataclasses.replace(BASE, sweep=((key, (1, 2)),)).validate()
    with pytest.raises(ConfigError, match=r"sweep\.lfd\.threshold value 1\.5: lfd\.threshold"):
        dataclasses.replace(BASE, sweep=(("lfd.threshold", (0.5, 1.5)),)).validate()
    with pytest.raises(ConfigError, match=r"sweep\.lfd\.term value 'x': lfd\.term must be one"):
        dataclasses.replace(BASE, sweep=(("lfd.term", ("x",)),)).validate()
    with pytest.raises(ConfigError, match="swept twice"):
        dataclasses.replace(BASE, lfd_sweep=(0.0,), sweep=(("lfd.ratio", (0.1,)),)).validate()
    with pytest.raises(ConfigError, match=r"sweep\.ppo\.gamma needs at least one value"):
        dataclasses.replace(BASE, sweep=(("ppo.gamma", ()),)).validate()

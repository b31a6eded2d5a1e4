"""D_p selection on synthetic data, the ratio schedule, D_p capacity and config validation."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.training.acme import running_statistics

from demoppo_jax import losses
from demoppo_jax.config import ConfigError, LfDConfig, PPOConfig, TrainConfig
from demoppo_jax.guidance import base
from demoppo_jax.guidance.base import DemoFrames, EpochContext
from demoppo_jax.guidance.kmeans import KMeansGuidance
from demoppo_jax.guidance.parts import weighted_loglik
from demoppo_jax.networks import make_networks
from demoppo_jax.train import make_train

N, OBS, ACT = 64, 3, 2


@pytest.fixture(scope="module")
def setup():
    """A tiny actor-critic, a normaliser fitted on E and E's (obs, action) samples."""
    net = make_networks(OBS, ACT, PPOConfig(policy_hidden=(8,), value_hidden=(8,)))
    pp, vp = net.init(jax.random.PRNGKey(0))
    rng = np.random.default_rng(0)
    e_obs = jnp.asarray(rng.normal(0.5, 2.0, size=(N, OBS)), jnp.float32)
    e_act = jnp.asarray(rng.uniform(-1, 1, size=(N, ACT)), jnp.float32)
    norm = running_statistics.update(net.init_normalizer(), e_obs)
    return net, pp, vp, norm, e_obs, e_act


def _demos(obs, act, seed=1):
    n = obs.shape[0]
    rng = np.random.default_rng(seed)
    return DemoFrames(
        obs=obs,
        next_obs=jnp.asarray(rng.normal(size=obs.shape), jnp.float32),
        action=act,
        reward=jnp.ones((n,)),
        terminated=jnp.zeros((n,)),
    )


def _select(setup, cfg: LfDConfig, demos, ratio):
    net, _, vp, norm, e_obs, e_act = setup
    method = KMeansGuidance(cfg, net, base.max_demo_frames(ratio, N, 1))
    e_td = jnp.tile(jnp.float32([-1.0, 1.0]), N // 2)  # E's TD errors: mean 0, std 1

    @jax.jit
    def fn(key, vp, norm, demos, ratio):
        ctx = EpochContext(
            key=key, epoch=jnp.int32(0), ratio=ratio, e_obs=e_obs, e_action=e_act,
            e_advantage=jnp.zeros((N,)), e_td=e_td, policy_params=None, value_params=vp,
            normalizer=norm, demos=demos, gamma=0.99, reward_scaling=1.0,
        )  # fmt: skip
        return method.batch(ctx)

    dp, m = fn(jax.random.PRNGKey(3), vp, norm, demos, jnp.float32(ratio))
    return dp, jax.tree.map(np.asarray, m)


CFG = LfDConfig(ratio=1.0, num_clusters=4, threshold_mode="quantile", threshold=1.0)


def test_own_frames_are_all_selected(setup):
    _, _, _, _, e_obs, e_act = setup
    dp, m = _select(setup, CFG, _demos(e_obs, e_act), 1.0)
    # ratio 1 -> capacity = |E| = 64 frames sampled, all active; each is one of E's own frames,
    # so its distance to the nearest centroid is <= the 1.0-quantile (max) of E's distances.
    assert dp.mask.shape == (N,)
    assert float(m["lfd/sampled"]) == N
    np.testing.assert_array_equal(np.asarray(dp.mask), np.ones(N))
    assert float(m["lfd/selected"]) == N
    assert float(m["lfd/selected_frac"]) == 1.0
    # The sampled frames are E's frames (obs and actions of the same rows).
    e = np.asarray(jnp.concatenate([e_obs, e_act], -1))
    got = np.asarray(jnp.concatenate([dp.obs, dp.raw_action], -1))  # clip transform: raw = a
    assert all(np.any(np.all(e == row, -1)) for row in got)


@pytest.mark.parametrize("limit,target", [(1.0, np.arctanh(1 - 1e-6)), (0.995, np.arctanh(0.995))])
def test_action_limit_bounds_a_tanh_policys_demo_targets(setup, limit, target):
    # saturated demo actions: the likelihood target is atanh(+-limit) (7.25 at 1.0, 2.99 at 0.995)
    _, _, vp, norm, e_obs, e_act = setup
    net = make_networks(
        OBS, ACT, PPOConfig(policy_hidden=(8,), value_hidden=(8,), action_transform="tanh")
    )
    act = jnp.tile(jnp.array([-1.0, 1.0]), (N, 1))  # every demo action saturated
    cfg = LfDConfig(ratio=1.0, num_clusters=4, threshold=1.0, action_limit=limit)
    dp, m = _select((net, None, vp, norm, e_obs, e_act), cfg, _demos(e_obs, act), 1.0)
    raw = np.asarray(dp.raw_action)
    np.testing.assert_allclose(np.abs(raw), target, rtol=1e-3)
    np.testing.assert_array_equal(np.sign(raw), np.sign(np.asarray(act)))
    assert float(m["lfd/sampled"]) == N


def test_partial_ratio_samples_floor_ratio_n(setup):
    _, _, _, _, e_obs, e_act = setup
    dp, m = _select(setup, CFG, _demos(e_obs, e_act), 0.25)
    # capacity = ceil(0.25 * 64) = 16 = floor(0.25 * 64) active frames, all selected.
    assert dp.mask.shape == (16,)
    assert float(m["lfd/sampled"]) == 16
    assert float(m["lfd/selected"]) == 16


def test_far_demos_select_nothing_and_loss_is_ppo(setup, cross_program):
    net, pp, _, norm, e_obs, e_act = setup
    dp, m = _select(setup, CFG, _demos(e_obs + 100.0, e_act), 1.0)
    np.testing.assert_array_equal(np.asarray(dp.mask), np.zeros(N))
    assert float(m["lfd/selected"]) == 0.0
    rng = np.random.default_rng(5)
    batch = losses.PPOBatch(
        obs=e_obs,
        raw_action=e_act,
        log_prob=jnp.asarray(rng.normal(size=(N,)) - 2.0, jnp.float32),
        advantage=jnp.asarray(rng.normal(size=(N,)), jnp.float32),
        target=jnp.zeros((N,)),
    )
    kw = dict(networks=net, clip_eps=0.2, entropy_coef=0.0, lfd_coef=1.0, aux_term=weighted_loglik)
    loss_dp, m_dp = jax.jit(lambda d: losses.policy_loss(pp, norm, batch, d, **kw))(dp)
    loss_ppo, m_ppo = jax.jit(lambda: losses.policy_loss(pp, norm, batch, None, **kw))()
    np.testing.assert_allclose(loss_dp, loss_ppo, **cross_program)
    assert float(m_dp["lfd/loss"]) == 0.0
    np.testing.assert_allclose(
        m_dp["train/policy_loss"], m_ppo["train/policy_loss"], **cross_program
    )


@pytest.mark.parametrize(
    "schedule,epoch,expected",
    [
        # ratio 0.3, stop_epoch 10, decay 0.5
        ("constant", 0, 0.3),
        ("constant", 9, 0.3),
        ("linear", 0, 0.3),  # 0.3 * (1 - 0/10)
        ("linear", 3, 0.21),  # 0.3 * (1 - 3/10) = 0.3 * 0.7
        ("linear", 9, 0.03),  # 0.3 * (1 - 9/10)
        ("exponential", 0, 0.3),  # 0.3 * 0.5^0
        ("exponential", 3, 0.0375),  # 0.3 * 0.5^3 = 0.3 / 8
        ("constant", 10, 0.0),  # at stop_epoch: off
        ("linear", 10, 0.0),
        ("exponential", 10, 0.0),
        ("constant", 25, 0.0),  # after stop_epoch: off
        ("exponential", 25, 0.0),
    ],
)
def test_scheduled_ratio(schedule, epoch, expected):
    cfg = LfDConfig(ratio=0.3, stop_epoch=10, schedule=schedule, decay=0.5)
    got = base.scheduled_ratio(cfg, jnp.float32(0.3), jnp.int32(epoch))
    np.testing.assert_allclose(float(got), expected, rtol=1e-6, atol=1e-8)


def test_scheduled_ratio_stop_epoch_zero_is_always_off():
    cfg = LfDConfig(ratio=0.3, stop_epoch=0, schedule="linear")
    assert float(base.scheduled_ratio(cfg, jnp.float32(0.3), jnp.int32(0))) == 0.0


@pytest.mark.parametrize(
    "ratio,batch,n_mb,expected",
    [
        (0.25, 100, 1, 25),  # ceil(25) = 25
        (0.25, 100, 4, 28),  # 25 -> next multiple of 4 = 28
        (0.5, 10, 3, 6),  # ceil(5) = 5 -> 6
        (0.01, 10, 4, 4),  # ceil(0.1) = 1 -> 4
        (0.0, 100, 1, 1),  # at least one slot even when LfD is off
        (0.0, 100, 8, 8),
        (1.0, 64, 1, 64),
        (0.33, 10, 1, 4),  # ceil(3.3) = 4
    ],
)
def test_max_demo_frames(ratio, batch, n_mb, expected):
    assert base.max_demo_frames(ratio, batch, n_mb) == expected


def test_capacity_covers_active_frames():
    # The float32 active count floor(ratio * |E|) never exceeds the capacity.
    for ratio in (0.1, 0.2, 0.3, 0.7, 1.0 / 3.0):
        for batch in (10, 100, 1000, 4096):
            cap = base.max_demo_frames(ratio, batch, 1)
            assert float(jnp.floor(jnp.float32(ratio) * batch)) <= cap


# ------------------------------------------------------------------------------------------
# config validation


def test_ratio_out_of_range():
    with pytest.raises(ConfigError, match="lfd.ratio"):
        LfDConfig(ratio=1.5).validate()
    with pytest.raises(ConfigError, match="lfd.ratio"):
        LfDConfig(ratio=-0.1).validate()


def test_num_clusters_bounds():
    with pytest.raises(ConfigError, match="lfd.num_clusters"):
        LfDConfig(ratio=0.1, num_clusters=0).validate()
    with pytest.raises(ConfigError, match="lfd.num_action_clusters"):
        LfDConfig(ratio=0.1, num_action_clusters=0).validate()
    with pytest.raises(ConfigError, match="lfd.num_clusters = 33"):
        LfDConfig(ratio=0.1, num_clusters=33).validate(batch_size=32)
    LfDConfig(ratio=0.1, num_clusters=32).validate(batch_size=32)
    # The same check through TrainConfig (batch = 4 envs x 8 steps = 32).
    ppo = PPOConfig(num_envs=4, unroll_length=8)
    with pytest.raises(ConfigError, match="num_clusters"):
        TrainConfig(
            env="probe_reach", ppo=ppo, lfd=LfDConfig(ratio=0.1, num_clusters=40)
        ).validate()
    with pytest.raises(ConfigError, match="lfd_sweep"):
        TrainConfig(env="probe_reach", ppo=ppo, lfd_sweep=(0.0, 1.5)).validate()


@pytest.mark.parametrize("bad", ["obs", "action"])
def test_make_train_rejects_demos_of_wrong_size(bad, reach_demos_factory):
    good = reach_demos_factory(16, 2)
    demos = good.replace(
        obs=jnp.zeros((16, 3)) if bad == "obs" else good.obs,
        next_obs=jnp.zeros((16, 3)) if bad == "obs" else good.next_obs,
        action=jnp.zeros((16, 5)) if bad == "action" else good.action,
    )
    cfg = TrainConfig(
        env="probe_reach",
        total_steps=32,
        num_eval_envs=0,
        ppo=PPOConfig(num_envs=4, unroll_length=8, policy_hidden=(4,), value_hidden=(4,)),
        lfd=LfDConfig(ratio=0.1, num_clusters=2),
    )
    # make_train validates and builds (nothing compiled) -> the error comes straight away.
    with pytest.raises(ValueError, match="obs/action sizes"):
        make_train(cfg, demos=demos)
    with pytest.raises(ValueError, match="needs demonstrations"):
        make_train(cfg, demos=None)
    make_train(cfg, demos=good)  # the right sizes are accepted

"""PPO policy loss on hand numbers, the eq. 5 demonstration term and KL early stopping."""

from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.training.acme import running_statistics

from demoppo_jax import losses
from demoppo_jax.config import PPOConfig, TrainConfig
from demoppo_jax.envs.wrappers import known_options
from demoppo_jax.guidance.base import AuxBatch
from demoppo_jax.guidance.parts import weighted_loglik
from demoppo_jax.networks import make_networks
from demoppo_jax.train import make_train

HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)  # 0.9189385


# ------------------------------------------------------------------------------------------
# hand-computed clipped surrogate


def _jit_policy_loss(net, clip_eps, entropy_coef, lfd_coef=1.0):
    """``losses.policy_loss`` jitted (one compile instead of op-by-op dispatch)."""
    fn = functools.partial(
        losses.policy_loss,
        networks=net,
        clip_eps=clip_eps,
        entropy_coef=entropy_coef,
        lfd_coef=lfd_coef,
        aux_term=weighted_loglik,
    )
    return jax.jit(fn)


def _constant_policy(mean: float, log_std: float):
    """A real (tiny) GaussianPolicy whose weights are zeroed so it outputs (mean, log_std)."""
    net = make_networks(1, 1, PPOConfig(policy_hidden=(2,), normalize_observations=False))
    pp, _ = net.init(jax.random.PRNGKey(0))
    pp = jax.tree.map(jnp.zeros_like, pp)
    pp["params"]["MLP_0"]["Dense_1"]["bias"] = jnp.array([mean])
    pp["params"]["log_std"] = jnp.array([log_std])
    return net, pp


def _hand_batch():
    # Policy: mean 0.5, log_std 0 (sigma = 1), so log pi(a) = -(a - 0.5)^2 / 2 - 0.9189385:
    #   a = [0.5, 1.5, -0.5]  ->  log pi = [-0.9189385, -1.4189385, -1.4189385]
    # The old log-probs are chosen so that the ratios are r = [1.5, 0.5, 1.1]:
    #   log pi_old = log pi - log r.
    a = np.array([0.5, 1.5, -0.5])
    logp = -((a - 0.5) ** 2) / 2 - HALF_LOG_2PI
    r = np.array([1.5, 0.5, 1.1])
    batch = losses.PPOBatch(
        obs=jnp.zeros((3, 1)),
        raw_action=jnp.asarray(a[:, None], jnp.float32),
        log_prob=jnp.asarray(logp - np.log(r), jnp.float32),
        advantage=jnp.array([1.0, -1.0, 2.0]),
        target=jnp.zeros((3,)),
    )
    return batch


def test_policy_loss_hand_numbers():
    net, pp = _constant_policy(0.5, 0.0)
    batch = _hand_batch()
    loss, m = _jit_policy_loss(net, 0.2, 0.1)(pp, None, batch, None)
    # Clipped surrogate, eps = 0.2, A = [1, -1, 2]:
    #   r=1.5, A= 1: min(1.5 *  1, 1.2 *  1) =  1.2
    #   r=0.5, A=-1: min(0.5 * -1, 0.8 * -1) = -0.8
    #   r=1.1, A= 2: min(1.1 *  2, 1.1 *  2) =  2.2
    #   policy_loss = -(1.2 - 0.8 + 2.2) / 3 = -0.8666667
    np.testing.assert_allclose(m["train/policy_loss"], -2.6 / 3, rtol=1e-6)
    # Entropy of N(., 1) in one dim: log_std + 0.5 (1 + log 2 pi) = 0 + 1.4189385
    np.testing.assert_allclose(m["train/entropy"], 0.5 + HALF_LOG_2PI, rtol=1e-6)
    # loss = ppo - 0.1 * entropy = -0.8666667 - 0.14189385 = -1.0085605
    np.testing.assert_allclose(loss, -2.6 / 3 - 0.1 * (0.5 + HALF_LOG_2PI), rtol=1e-6)
    # k3 KL estimator mean(r - 1 - log r):
    #   1.5: 0.5 - 0.4054651 = 0.0945349
    #   0.5: -0.5 + 0.6931472 = 0.1931472
    #   1.1: 0.1 - 0.0953102 = 0.0046898
    #   mean = 0.2923719 / 3 = 0.0974573
    np.testing.assert_allclose(m["train/approx_kl"], 0.2923719 / 3, rtol=1e-5)
    # clip_frac: |r - 1| > 0.2 for r = 1.5 and 0.5, not 1.1 -> 2/3
    np.testing.assert_allclose(m["train/clip_frac"], 2.0 / 3.0, rtol=1e-6)


def test_policy_loss_hand_numbers_log_std():
    # Same actions, sigma = 2 (log_std = log 2): log pi(a) = -(a - 0.5)^2 / 8 - log 2 - 0.9189385.
    # With log pi_old = log pi (ratio 1 everywhere): surrogate = mean(A) = (1 - 1 + 2)/3,
    # KL = 0, clip_frac = 0, entropy = log 2 + 1.4189385 = 2.1120857.
    net, pp = _constant_policy(0.5, math.log(2.0))
    a = np.array([0.5, 1.5, -0.5])
    logp = -((a - 0.5) ** 2) / 8 - math.log(2.0) - HALF_LOG_2PI
    batch = dataclasses.replace(_hand_batch(), log_prob=jnp.asarray(logp, jnp.float32))
    _, m = _jit_policy_loss(net, 0.2, 0.0)(pp, None, batch, None)
    np.testing.assert_allclose(m["train/policy_loss"], -2.0 / 3.0, rtol=1e-6)
    np.testing.assert_allclose(m["train/entropy"], math.log(2.0) + 0.5 + HALF_LOG_2PI, rtol=1e-6)
    np.testing.assert_allclose(m["train/approx_kl"], 0.0, atol=1e-7)
    assert float(m["train/clip_frac"]) == 0.0


# ------------------------------------------------------------------------------------------
# eq. 5 demonstration term


def _tiny_net_and_data(mask):
    cfg = PPOConfig(policy_hidden=(4,), value_hidden=(4,))
    net = make_networks(3, 2, cfg)
    pp, _ = net.init(jax.random.PRNGKey(1))
    rng = np.random.default_rng(0)
    m = len(mask)
    # A non-trivial normaliser, so normalisation is on the differentiated path too.
    norm = running_statistics.update(
        net.init_normalizer(), jnp.asarray(rng.normal(1.0, 2.0, size=(64, 3)), jnp.float32)
    )
    dp = AuxBatch(
        obs=jnp.asarray(rng.normal(size=(m, 3)), jnp.float32),
        raw_action=jnp.asarray(rng.uniform(-1, 1, size=(m, 2)), jnp.float32),
        weight=jnp.asarray(rng.normal(size=(m,)), jnp.float32),
        mask=jnp.asarray(mask, jnp.float32),
    )
    batch = losses.PPOBatch(
        obs=jnp.asarray(rng.normal(size=(8, 3)), jnp.float32),
        raw_action=jnp.asarray(rng.normal(size=(8, 2)), jnp.float32),
        log_prob=jnp.asarray(rng.normal(size=(8,)) - 2.0, jnp.float32),
        advantage=jnp.asarray(rng.normal(size=(8,)), jnp.float32),
        target=jnp.zeros((8,)),
    )
    return net, pp, norm, dp, batch


def _lfd_term(p, norm, dp, net):
    """Eq. 5's term computed apart from policy_loss: its own forward pass over the D_p rows."""
    mean, log_std = net.dist_params(p, norm, dp.obs)
    return weighted_loglik(dp, net.raw_log_prob(dp.raw_action, mean, log_std), "unclipped", 0.2)


def test_lfd_term_zero_mask_is_exactly_zero_and_loss_is_ppo(cross_program):
    net, pp, norm, dp, batch = _tiny_net_and_data([0.0] * 6)
    term, _ = jax.jit(lambda p: _lfd_term(p, norm, dp, net))(pp)
    assert float(term) == 0.0
    ploss = _jit_policy_loss(net, 0.2, 0.01)
    # compiled with XLA's default CPU options, as a run compiles it (the suite's XLA_FLAGS change
    # them, and without fusion emitters the entropy metric's mean rounds one ulp apart)
    default = known_options(
        {"xla_cpu_use_fusion_emitters": True, "xla_backend_optimization_level": 3}
    )
    (loss_dp, m_dp), g_dp = jax.jit(
        lambda p, d: jax.value_and_grad(ploss, has_aux=True)(p, norm, batch, d),
        compiler_options=default,
    )(pp, dp)
    (loss_ppo, m_ppo), g_ppo = jax.jit(
        lambda p: jax.value_and_grad(ploss, has_aux=True)(p, norm, batch, None),
        compiler_options=default,
    )(pp)
    np.testing.assert_allclose(loss_dp, loss_ppo, **cross_program)
    assert float(m_dp["lfd/loss"]) == 0.0
    for k, v in m_ppo.items():
        np.testing.assert_allclose(m_dp[k], v, **cross_program, err_msg=k)
    # ... and so are the gradients.
    jax.tree.map(lambda a, b: np.testing.assert_allclose(a, b, **cross_program), g_dp, g_ppo)


def test_policy_loss_with_dp_is_ppo_plus_lfd_term():
    # E and D_p share one forward pass in policy_loss; it must equal the two computed apart.
    net, pp, norm, dp, batch = _tiny_net_and_data([1.0, 0.0, 1.0, 1.0, 0.0, 1.0])
    coef = 0.7
    ploss = functools.partial(
        losses.policy_loss,
        networks=net,
        clip_eps=0.2,
        entropy_coef=0.01,
        lfd_coef=coef,
        aux_term=weighted_loglik,
    )

    def apart(p):
        ppo, _ = ploss(p, norm, batch, None)
        return ppo + coef * _lfd_term(p, norm, dp, net)[0]

    (joint, m), g_joint = jax.jit(
        jax.value_and_grad(lambda p: ploss(p, norm, batch, dp), has_aux=True)
    )(pp)
    sep, g_sep = jax.jit(jax.value_and_grad(apart))(pp)
    np.testing.assert_allclose(joint, sep, rtol=1e-6)
    np.testing.assert_allclose(m["lfd/loss"], _lfd_term(pp, norm, dp, net)[0], rtol=1e-6)
    jax.tree.map(
        lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-7), g_joint, g_sep
    )


def test_lfd_term_gradient_is_eq5():
    mask = [1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0]
    net, pp, norm, dp, _ = _tiny_net_and_data(mask)
    grad = jax.jit(jax.grad(lambda p: _lfd_term(p, norm, dp, net)[0]))(pp)

    # By hand: -(1 / N_Dp) sum_{i in D_p} A_i grad log pi(a_i | s_i), one frame at a time.
    def logp_one(p, s, a):
        mean, log_std = net.dist_params(p, norm, s[None])
        return net.raw_log_prob(a[None], mean, log_std)[0]

    grad_logp_one = jax.jit(jax.grad(logp_one))
    n_dp = sum(mask)  # 4
    expected = jax.tree.map(jnp.zeros_like, pp)
    for i, w in enumerate(mask):
        if w == 0:
            continue
        g = grad_logp_one(pp, dp.obs[i], dp.raw_action[i])
        w_i = dp.weight[i] / n_dp
        expected = jax.tree.map(lambda e, gi, w=w_i: e - w * gi, expected, g)
    jax.tree.map(
        lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6), grad, expected
    )
    # Sanity: the gradient is not trivially zero.
    assert max(float(jnp.max(jnp.abs(x))) for x in jax.tree.leaves(grad)) > 1e-3


# ------------------------------------------------------------------------------------------
# KL early stopping inside the compiled trainer


def _kl_config(target_kl: float, update_epochs: int) -> TrainConfig:
    ppo = PPOConfig(
        num_envs=4,
        unroll_length=8,
        num_minibatches=1,  # full batch
        update_epochs=update_epochs,
        policy_lr=0.05,
        value_lr=1e-3,
        target_kl=target_kl,
        policy_hidden=(8,),
        value_hidden=(8,),
    )
    return TrainConfig(
        env="probe_reach", total_steps=ppo.batch_size, epochs_per_chunk=1, num_eval_envs=0, ppo=ppo
    )


def _one_epoch(cfg: TrainConfig, state):
    trainer = make_train(cfg)
    state, metrics = trainer.chunk(state, None)
    return state, jax.tree.map(np.asarray, metrics)


@pytest.fixture(scope="module")
def kl_runs():
    # The three configs differ only in SGD settings, so they share one initial state (the
    # same one each would build from seed 0; one init compile instead of three).
    t0 = make_train(_kl_config(1e-6, 5))
    init = lambda: t0.init_runs(t0.run_keys(), t0.run_ratios())  # fresh (chunk donates it)
    return {
        "tiny": _one_epoch(_kl_config(1e-6, 5), init()),
        "off": _one_epoch(_kl_config(0.0, 5), init()),
        "single": _one_epoch(_kl_config(1e-6, 1), init()),
    }


def test_kl_early_stopping_masks_updates(kl_runs):
    _, m = kl_runs["tiny"]
    updates = float(m["train/policy_updates"][0, 0])
    assert updates < 5
    # The first step runs at pi = pi_old (KL 0) and a step of lr 0.05 overshoots 1.5e-6 at once.
    assert updates == 1
    assert float(m["train/kl_stopped"][0, 0]) == 1.0


def test_kl_off_runs_every_update(kl_runs):
    _, m = kl_runs["off"]
    assert float(m["train/policy_updates"][0, 0]) == 5
    assert float(m["train/kl_stopped"][0, 0]) == 0.0
    # The same big steps do move the policy far (so "tiny" really was stopped by the KL).
    assert float(m["train/approx_kl_last"][0, 0]) > 1.5e-6


def test_masked_updates_leave_policy_as_after_unmasked_steps(kl_runs):
    state_tiny, _ = kl_runs["tiny"]
    state_single, m_single = kl_runs["single"]
    assert float(m_single["train/policy_updates"][0, 0]) == 1
    jax.tree.map(
        lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7),
        state_tiny.policy_params,
        state_single.policy_params,
    )
    # The policy optimiser state is frozen too (Adam's step count stays at 1).
    jax.tree.map(
        lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7),
        state_tiny.policy_opt_state,
        state_single.policy_opt_state,
    )
    # Value updates are not KL-masked: 5 value steps differ from 1.
    diff = jax.tree.map(
        lambda a, b: float(jnp.max(jnp.abs(a - b))),
        state_tiny.value_params,
        state_single.value_params,
    )
    assert max(jax.tree.leaves(diff)) > 0


@pytest.mark.parametrize("prec", ["default", "highest"])
def test_network_matmuls_keep_their_precision_under_a_global_highest(prec):
    # The physics runs under jax_default_matmul_precision=highest; the MLPs carry their own.
    import re

    net = make_networks(3, 2, PPOConfig(policy_hidden=(4,), value_hidden=(4,),
                                        network_precision=prec))  # fmt: skip
    pp, vp = net.init(jax.random.PRNGKey(0))
    x = jnp.ones((5, 3))
    with jax.default_matmul_precision("highest"):
        txt = jax.jit(
            lambda p, v: net.value.apply(v, x).sum() + net.policy.apply(p, x)[0].sum()
            + jnp.dot(x, x.T).sum()  # an unannotated matmul, as in the physics
        ).lower(pp, vp).as_text()  # fmt: skip
    found = re.findall(r"precision = \[(\w+), \w+\]", txt)
    # 4 Dense layers (2 policy, 2 value) at ``prec`` + the unannotated one at HIGHEST
    expected = {"DEFAULT": 4, "HIGHEST": 1} if prec == "default" else {"HIGHEST": 5}
    assert {k: found.count(k) for k in set(found)} == expected, found


def test_obs_clip_bounds_a_feature_that_was_constant():
    """A feature constant so far (JAKA's press depth, 0 until a first press) has its std clamped
    at 1e-6 by the running statistics, so its first change normalises to ~1e5; ``obs_clip``
    bounds it (and leaves ordinary features alone)."""
    batch = jnp.array([[0.0, -1.0], [0.0, 1.0]])  # feature 0 constant, feature 1 has std 1
    obs = jnp.array([[0.5, 0.5]])
    for clip, want in ((None, 0.5 / 1e-6), (10.0, 10.0)):
        net = make_networks(2, 1, PPOConfig(policy_hidden=(2,), value_hidden=(2,), obs_clip=clip))
        norm = running_statistics.update(net.init_normalizer(), batch)
        np.testing.assert_allclose(net.normalize(norm, obs), [[want, 0.5]], rtol=1e-3)
    with pytest.raises(ValueError, match="ppo.obs_clip must be > 0 or null"):
        PPOConfig(obs_clip=0.0).validate()


def test_dp_term_forms_by_hand():
    """lfd.term: unclipped = eq. 5; clipped = PPO's surrogate vs pi_old; separate = 0 here."""
    # log pi on three D_p frames; pi_old chosen so r = [1.5, 0.5, 1.1]; A = [1, -2, 3]; frame 2
    # is masked out. unclipped: -(1*lp0 - 2*lp1) / 2.
    # clipped (eps 0.2): min(1.5*1, 1.2*1) = 1.2 and min(0.5*-2, 0.8*-2) = -1.6 -> -(1.2-1.6)/2
    logp = jnp.array([-0.9, -1.4, -1.4])
    dp = AuxBatch(
        obs=jnp.zeros((3, 1)), raw_action=jnp.zeros((3, 1)),
        weight=jnp.array([1.0, -2.0, 3.0]), mask=jnp.array([1.0, 1.0, 0.0]),
        log_prob=logp - jnp.log(jnp.array([1.5, 0.5, 1.1])),
    )  # fmt: skip
    want = {"unclipped": -(-0.9 + 2.8) / 2, "clipped": 0.2, "separate": 0.0}
    for i, (form, value) in enumerate(want.items()):
        for mode in (form, jnp.int32(i)):  # static name and traced index agree
            term, mean_logp = weighted_loglik(dp, logp, mode, 0.2)
            np.testing.assert_allclose(term, value, rtol=1e-6, atol=1e-7, err_msg=form)
            np.testing.assert_allclose(mean_logp, -1.15, rtol=1e-6)

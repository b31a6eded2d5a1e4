"""GAE: ``compute_gae`` against a plain Python loop, Brax's implementation and a hand example."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from brax.training.agents.ppo import losses as brax_losses

from demoppo_jax.gae import compute_gae


def _loop_gae(rewards, values, next_values, termination, done, gamma, lam):
    """Reference: the textbook backward recursion, one env and one step at a time (float64)."""
    t_len, b = rewards.shape
    adv = np.zeros((t_len, b))
    for j in range(b):
        acc = 0.0
        for t in reversed(range(t_len)):
            # A terminal s_{t+1} has value 0; a truncated one keeps V(s_{t+1}) (next_values).
            delta = rewards[t, j] + gamma * (1.0 - termination[t, j]) * next_values[t, j]
            delta -= values[t, j]
            # Any episode end (terminated or truncated) cuts the recursion.
            acc = delta + gamma * lam * (1.0 - done[t, j]) * acc
            adv[t, j] = acc
    return adv, adv + values


def _random_rollout(seed, t_len=23, b=5):
    rng = np.random.default_rng(seed)
    rewards = rng.normal(size=(t_len, b)).astype(np.float32)
    values = rng.normal(size=(t_len, b)).astype(np.float32)
    next_values = rng.normal(size=(t_len, b)).astype(np.float32)
    termination = (rng.uniform(size=(t_len, b)) < 0.15).astype(np.float32)
    truncation = ((rng.uniform(size=(t_len, b)) < 0.15) & (termination == 0)).astype(np.float32)
    done = np.maximum(termination, truncation)
    assert termination.sum() > 0 and truncation.sum() > 0
    return rewards, values, next_values, termination, truncation, done


@pytest.mark.parametrize("gamma,lam", [(0.99, 0.95), (0.9, 0.0), (0.97, 1.0)])
def test_matches_python_loop_with_terminations_and_truncations(gamma, lam):
    r, v, nv, term, trunc, done = _random_rollout(seed=int(gamma * 100 + lam * 10))
    adv, target = compute_gae(*map(jnp.asarray, (r, v, nv, term, done)), gamma, lam)
    ref_adv, ref_target = _loop_gae(r, v, nv, term, done, gamma, lam)
    np.testing.assert_allclose(adv, ref_adv, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(target, ref_target, rtol=1e-5, atol=1e-5)

    # At a truncation the advantage is the one-step TD error that *bootstraps* next_values;
    # at a termination it is r - V(s) (no bootstrap). Both cut the recursion.
    adv = np.asarray(adv)
    tr_t, tr_b = np.nonzero(trunc)
    np.testing.assert_allclose(
        adv[tr_t, tr_b],
        r[tr_t, tr_b] + gamma * nv[tr_t, tr_b] - v[tr_t, tr_b],
        rtol=1e-5,
        atol=1e-5,
    )
    te_t, te_b = np.nonzero(term)
    np.testing.assert_allclose(adv[te_t, te_b], r[te_t, te_b] - v[te_t, te_b], rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("lam", [0.0, 0.95, 1.0])
def test_matches_brax_without_truncation(lam):
    """Brax's GAE on a trajectory whose next values are the values shifted by one + bootstrap.

    Brax returns (vs, advantages): ``vs - values`` is the GAE(lambda) advantage, i.e. our
    advantages and ``vs`` our value targets for any lambda. Brax's second output is
    r + gamma (1-term) vs_{t+1} - V(s_t) = delta_t + gamma (1-term) A_{t+1} (no lambda on the
    tail), which coincides with GAE only at lambda = 1.
    """
    gamma = 0.97
    rng = np.random.default_rng(7)
    t_len, b = 31, 4
    rewards = rng.normal(size=(t_len, b)).astype(np.float32)
    values = rng.normal(size=(t_len, b)).astype(np.float32)
    bootstrap = rng.normal(size=(b,)).astype(np.float32)
    termination = (rng.uniform(size=(t_len, b)) < 0.1).astype(np.float32)
    assert termination.sum() > 0
    truncation = np.zeros_like(termination)
    next_values = np.concatenate([values[1:], bootstrap[None]], axis=0)

    vs, brax_adv = brax_losses.compute_gae(
        truncation=jnp.asarray(truncation),
        termination=jnp.asarray(termination),
        rewards=jnp.asarray(rewards),
        values=jnp.asarray(values),
        bootstrap_value=jnp.asarray(bootstrap),
        lambda_=lam,
        discount=gamma,
    )
    adv, target = compute_gae(
        jnp.asarray(rewards),
        jnp.asarray(values),
        jnp.asarray(next_values),
        jnp.asarray(termination),
        jnp.asarray(termination),  # done = termination (no truncations)
        gamma,
        lam,
    )
    np.testing.assert_allclose(adv, np.asarray(vs) - values, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(target, vs, rtol=1e-5, atol=1e-5)
    if lam == 1.0:
        np.testing.assert_allclose(adv, brax_adv, rtol=1e-5, atol=1e-5)


def test_hand_computed_three_steps():
    # gamma = 0.9, lambda = 0.5 (gamma * lambda = 0.45); step 1 is a truncation (done, not
    # terminal: bootstraps next_values), step 2 a termination (no bootstrap).
    #   r  = [1, 2, 3]     V = [0.5, 1.0, 1.5]     V' = [1.0, 1.5, 2.0]
    #   delta_2 = 3 + 0             - 1.5 = 1.5                    A_2 = 1.5
    #   delta_1 = 2 + 0.9 * 1.5     - 1.0 = 2.35   (done: cut)     A_1 = 2.35
    #   delta_0 = 1 + 0.9 * 1.0     - 0.5 = 1.4                    A_0 = 1.4 + 0.45 * 2.35
    #                                                                  = 2.4575
    #   targets = A + V = [2.9575, 3.35, 3.0]
    r = jnp.array([[1.0], [2.0], [3.0]])
    v = jnp.array([[0.5], [1.0], [1.5]])
    nv = jnp.array([[1.0], [1.5], [2.0]])
    term = jnp.array([[0.0], [0.0], [1.0]])
    done = jnp.array([[0.0], [1.0], [1.0]])
    adv, target = compute_gae(r, v, nv, term, done, 0.9, 0.5)
    np.testing.assert_allclose(adv[:, 0], [2.4575, 2.35, 1.5], rtol=1e-6)
    np.testing.assert_allclose(target[:, 0], [2.9575, 3.35, 3.0], rtol=1e-6)

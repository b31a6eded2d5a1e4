"""Guidance methods behind one interface: each term by hand, BC pre-training, each method end to
end (probe env, tiny sizes) and one compile per method."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.training.acme import running_statistics
from hydra import compose, initialize_config_dir

from demoppo_jax import guidance
from demoppo_jax.config import ConfigError, LfDConfig, PPOConfig, TrainConfig
from demoppo_jax.guidance.base import EpochContext, max_demo_frames
from demoppo_jax.guidance.bc import bc_loss
from demoppo_jax.networks import make_networks
from demoppo_jax.train import make_train

N, OBS, ACT = 16, 3, 2


@pytest.fixture(scope="module")
def tiny(reach_demos_factory):
    net = make_networks(OBS, ACT, PPOConfig(policy_hidden=(8,), value_hidden=(8,)))
    pp, vp = net.init(jax.random.PRNGKey(0))
    rng = np.random.default_rng(0)
    e_obs = jnp.asarray(rng.normal(size=(N, OBS)), jnp.float32)
    norm = running_statistics.update(net.init_normalizer(), e_obs)
    demos = reach_demos_factory(n=64, size=OBS)
    demos = demos.replace(action=demos.action[:, :ACT])
    return net, pp, vp, norm, e_obs, demos


def _ctx(tiny, epoch=0, ratio=0.5, advantage=None, hparams=None):
    net, pp, vp, norm, e_obs, demos = tiny
    adv = jnp.linspace(-1.5, 2.5, N) if advantage is None else advantage
    return EpochContext(
        key=jax.random.PRNGKey(7), epoch=jnp.int32(epoch), ratio=jnp.float32(ratio),
        e_obs=e_obs, e_action=jnp.zeros((N, ACT)), e_advantage=adv, e_td=jnp.zeros((N,)),
        policy_params=pp, value_params=vp, normalizer=norm, demos=demos, gamma=0.99,
        reward_scaling=1.0, hparams=hparams or {},
    )  # fmt: skip


def _logp(tiny, aux):
    net, pp, _, norm, _, _ = tiny
    mean, log_std = net.dist_params(pp, norm, aux.obs)
    return net.raw_log_prob(aux.raw_action, mean, log_std)


@pytest.mark.parametrize("form,epoch", [("paper", 0), ("paper", 3), ("code", 3)])
def test_dapg_term_is_its_formula(tiny, form, epoch):
    """-(1/|E|) sum_D w log pi(a|s), w = lambda0 lambda1^k (x max_E A in the paper's form), over
    the floor(ratio |E|) sampled frames."""
    cfg = LfDConfig(ratio=0.5, method="dapg", dapg_weight=form, dapg_lambda0=0.2)
    cap = max_demo_frames(0.75, N, 1)  # 12 rows, 8 of them active at ratio 0.5
    method = guidance.make(cfg, tiny[0], cap)
    aux, m = method.batch(_ctx(tiny, epoch=epoch))
    np.testing.assert_array_equal(aux.mask, [1.0] * 8 + [0.0] * 4)
    w = 0.2 * 0.95**epoch * (2.5 if form == "paper" else 1.0)
    np.testing.assert_allclose(m["lfd/weight"], w, rtol=1e-6)
    logp = _logp(tiny, aux)
    term, _ = method.term(aux, logp, "unclipped", 0.2)
    np.testing.assert_allclose(term, -np.sum(w * np.asarray(logp)[:8]) / N, rtol=1e-5)


def test_bc_aux_term_is_its_formula(tiny):
    """-coef decay^k mean_D log pi(a|s) over the sampled frames; coef applied by policy_loss."""
    cfg = LfDConfig(ratio=0.5, method="bc_aux", decay=0.9)
    method = guidance.make(cfg, tiny[0], max_demo_frames(0.5, N, 1))
    aux, _ = method.batch(_ctx(tiny, epoch=2))
    assert float(aux.mask.sum()) == 8
    logp = _logp(tiny, aux)
    term, mean_logp = method.term(aux, logp, "unclipped", 0.2)
    np.testing.assert_allclose(term, -(0.9**2) * np.mean(logp), rtol=1e-5)
    np.testing.assert_allclose(mean_logp, np.mean(logp), rtol=1e-5)
    # a swept decay arrives traced and gives the same
    aux2, _ = method.batch(_ctx(tiny, epoch=2, hparams={"lfd.decay": jnp.float32(0.9)}))
    np.testing.assert_allclose(aux2.weight, aux.weight, rtol=1e-6)


def test_bc_pretraining_lowers_the_bc_loss(tiny):
    net, pp, _, norm, _, demos = tiny
    cfg = LfDConfig(ratio=0.5, method="bc_init", bc_steps=300, bc_batch=32, holdout=0.0)
    method = guidance.make(cfg, net, 8)
    assert method.pretrains() and not method.uses_batch
    new_pp, new_norm, first_last = jax.jit(lambda k, p, n, d: method.pretrain(k, p, n, d, {}))(
        jax.random.PRNGKey(1), pp, norm, demos
    )
    raw = net.env_action_to_raw(demos.action)
    before = bc_loss(net, pp, new_norm, demos.obs, raw)
    after = bc_loss(net, new_pp, new_norm, demos.obs, raw)
    assert float(after) < 0.1 * float(before), (before, after)
    assert float(first_last[1]) < 0.1 * float(first_last[0])
    assert int(new_norm.count.to_numpy()) == int(norm.count.to_numpy()) + 64  # took in the demos
    # the log std is not cloned: PPO starts with the exploration it was initialised with
    np.testing.assert_array_equal(new_pp["params"]["log_std"], pp["params"]["log_std"])


def test_unknown_method_fails_before_compile_with_the_list():
    listed = "lfd.method must be one of kmeans, bc_init, dapg, bc_aux; got 'dapgg'"
    with pytest.raises(ConfigError, match=listed):
        guidance.validate(TrainConfig(lfd=LfDConfig(ratio=0.2, method="dapgg")))
    with pytest.raises(ConfigError, match=listed):
        make_train(TrainConfig(lfd=LfDConfig(ratio=0.2, method="dapgg")))
    assert tuple(guidance.METHODS) == ("kmeans", "bc_init", "dapg", "bc_aux")


# ------------------------------------------------------------------------------------------
# each method in the trainer: one compiled chunk, a ratio-0 member that is plain PPO

SMALL_PPO = PPOConfig(
    num_envs=4, unroll_length=8, update_epochs=2, policy_hidden=(8,), value_hidden=(8,)
)
SMALL = TrainConfig(
    env="probe_reach", total_steps=4 * SMALL_PPO.batch_size, epochs_per_chunk=2,
    num_eval_envs=0, ppo=SMALL_PPO, lfd_sweep=(0.0, 0.3),
)  # fmt: skip


@pytest.mark.parametrize("method", ["bc_init", "dapg", "bc_aux"])
def test_method_trains_in_one_compiled_chunk(method, reach_demos):
    lfd = LfDConfig(
        ratio=0.3, method=method, bc_steps=50, term="unclipped", decay=0.5, dapg_weight="code"
    )
    trainer = make_train(dataclasses.replace(SMALL, lfd=lfd), demos=reach_demos)
    state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    if method == "bc_init":
        bc = np.asarray(state.guidance["bc_loss"])
        assert np.all(np.isnan(bc[0])) and bc[1, 1] < bc[1, 0]  # ratio-0 member: no BC
    for _ in range(2):
        state, m = trainer.chunk(state, trainer.demos)
    assert trainer.chunk._cache_size() == 1
    assert int(state.epoch[0]) == 4
    assert np.all(np.asarray(m["health/finite_params"]) == 1.0)
    assert np.all(np.isfinite(np.asarray(m["lfd/holdout_logprob"])))
    if method == "bc_init":
        assert "lfd/loss" not in m and "lfd/bc_loss_end" in m  # plain PPO after pre-training
    else:
        sampled = np.asarray(m["lfd/sampled"])
        np.testing.assert_array_equal(sampled[0], 0.0)
        np.testing.assert_array_equal(sampled[1], 9.0)  # floor(0.3 * 32)
        w = np.asarray(m["lfd/weight"])[1]
        assert w[1] < w[0]  # the weight decays with the epoch
        assert np.all(np.asarray(m["lfd/loss"])[0] == 0.0)  # ratio 0: no rows, no term


# ------------------------------------------------------------------------------------------
# the CLI: lfd=<method> groups, end to end, and the run's policy loads for evaluation


@pytest.mark.parametrize("method", ["dapg", "bc_init", "bc_aux"])
def test_cli_run_of_each_method(method, tmp_path):
    from pathlib import Path

    import yaml

    from demoppo_jax import checkpoint as ckpt
    from demoppo_jax import demos as demos_lib
    from demoppo_jax.experiments import run as run_cli

    rng = np.random.default_rng(0)
    obs = rng.uniform(-0.8, 0.8, (128, 2)).astype(np.float32)
    data = demos_lib.from_arrays(obs, obs[::-1], obs, np.ones(128), np.zeros(128),
                                 env="probe_reach")  # fmt: skip
    demos_lib.save(data, tmp_path / "demos.npz")
    d = tmp_path / "run"
    overrides = ["env=probe_reach", "preset=tiny", "logging.progress=false",
                 "logging.tensorboard=false", "compilation_cache_dir=null", "num_eval_envs=2",
                 "total_steps=64", f"lfd={method}", "lfd.ratio=0.5", "lfd.bc_steps=20",
                 f"lfd.demos={tmp_path / 'demos.npz'}", f"logging.run_dir={d}"]  # fmt: skip
    conf = str((Path(run_cli.__file__).parent / "conf").absolute())
    with initialize_config_dir(config_dir=conf, version_base="1.3"):
        summary = run_cli.train(compose("config", overrides=overrides), overrides=overrides)
    assert summary["exit_code"] == 0 and summary["epochs"] == 2
    assert yaml.safe_load((d / "config.yaml").read_text())["lfd"]["method"] == method
    _, _, _, info = ckpt.load_policy_params(d)  # the state tree the method saved restores
    assert info["epoch"] == 2


def test_dapg_lambdas_swept_equal_the_runs_trained_apart(reach_demos):
    lfd = LfDConfig(ratio=0.3, method="dapg", term="unclipped")
    sweep = (("lfd.dapg_lambda0", (0.01, 0.5)), ("lfd.dapg_lambda1", (0.8,)))
    cfg = dataclasses.replace(SMALL, lfd=lfd, lfd_sweep=(), sweep=sweep, total_steps=64)
    trainer = make_train(cfg, demos=reach_demos)
    state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    _, m = jax.device_get(trainer.chunk(state, trainer.demos))
    for r in (1,):  # the non-first grid point: its traced lambdas against static ones
        solo = make_train(cfg.at(cfg.run_values(r)), demos=reach_demos)
        _, m1 = jax.device_get(solo.chunk(solo.init_runs(solo.run_keys(), solo.run_ratios()),
                                          solo.demos))  # fmt: skip
        for k, v in m1.items():
            np.testing.assert_allclose(m[k][r], v[0], rtol=2e-5, atol=1e-6, err_msg=k)
    # epoch 0: both runs see the same E, so the same max advantage (the paper's form)
    np.testing.assert_allclose(m["lfd/weight"][1, 0] / m["lfd/weight"][0, 0], 50.0, rtol=1e-5)

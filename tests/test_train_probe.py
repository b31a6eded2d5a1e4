"""End-to-end training on the pure-JAX probe envs (tiny sizes, compiled trainers shared)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from demoppo_jax.config import LfDConfig, PPOConfig, TrainConfig
from demoppo_jax.envs.wrappers import known_options
from demoppo_jax.train import make_train

# ------------------------------------------------------------------------------------------
# configs

# On a GPU the networks run in full float32 here (its default is TF32 matmuls, which a batched
# and an unbatched program round differently), and training runs compiled as two programs agree
# to float rounding grown over 20 epochs, not to XLA:CPU's 1e-5.
_ON_CPU = jax.default_backend() == "cpu"
_NET = {} if _ON_CPU else {"network_precision": "highest"}
_RUNS_TOL = dict(rtol=1e-5, atol=1e-6) if _ON_CPU else dict(rtol=1e-3, atol=1e-5)

REACH_PPO = PPOConfig(
    num_envs=8,
    unroll_length=16,
    update_epochs=10,
    policy_lr=3e-3,
    value_lr=1e-2,
    gamma=0.9,
    gae_lambda=0.9,
    target_kl=0.0,
    policy_hidden=(16,),
    value_hidden=(16,),
    **_NET,
)
REACH = TrainConfig(
    env="probe_reach",
    total_steps=20 * REACH_PPO.batch_size,  # 20 epochs
    epochs_per_chunk=5,  # 4 chunk calls
    num_eval_envs=16,
    ppo=REACH_PPO,
)
EP_LEN = 8  # probe_reach default episode length

SMALL_PPO = PPOConfig(
    num_envs=4, unroll_length=8, update_epochs=2, policy_hidden=(8,), value_hidden=(8,), **_NET
)
SMALL_LFD = LfDConfig(ratio=0.3, num_clusters=3, kmeans_iters=5, advantage="td")
SMALL = TrainConfig(
    env="probe_reach",
    total_steps=2 * SMALL_PPO.batch_size,  # 2 epochs, one chunk
    epochs_per_chunk=2,
    num_eval_envs=0,
    ppo=SMALL_PPO,
)


def _run(trainer, keys=None, demos=None):
    """Trains all chunks; returns (final state, metrics stacked [runs, epochs], chunk calls)."""
    keys = trainer.run_keys() if keys is None else keys
    ratios = trainer.run_ratios()[: keys.shape[0]]
    state = trainer.init_runs(keys, ratios)
    chunks = []
    n = trainer.config.num_epochs // trainer.config.chunk_epochs
    for _ in range(n):
        state, m = trainer.chunk(state, demos)
        chunks.append(jax.tree.map(np.asarray, m))
    metrics = {k: np.concatenate([c[k] for c in chunks], axis=1) for k in chunks[0]}
    return state, metrics, n


def _train_metrics(m):
    return {k: v for k, v in m.items() if k.startswith("train/")}


# ------------------------------------------------------------------------------------------
# (a) probe_value: V(s) -> 1


def test_probe_value_learns_value_one():
    ppo = dataclasses.replace(
        SMALL_PPO, update_epochs=20, value_lr=3e-2, policy_hidden=(4,), value_hidden=(16,)
    )
    cfg = TrainConfig(
        env="probe_value", total_steps=4 * ppo.batch_size, epochs_per_chunk=4,
        num_eval_envs=0, ppo=ppo,
    )  # fmt: skip
    trainer = make_train(cfg)
    state, m, _ = _run(trainer)
    # Every step is terminal with reward 1, so the GAE target is exactly 1.
    np.testing.assert_allclose(m["train/reward_mean"], 1.0)
    obs = jnp.ones((1, 2))
    vp = jax.tree.map(lambda x: x[0], state.value_params)
    norm = jax.tree.map(lambda x: x[0], state.normalizer)
    v = float(trainer.networks.value_apply(vp, norm, obs)[0])
    assert abs(v - 1.0) < 0.1, v
    assert m["train/value_loss"][0, -1] < m["train/value_loss"][0, 0]


# ------------------------------------------------------------------------------------------
# (b) PPO solves probe_reach; (d) one compile across chunk calls


@pytest.fixture(scope="module")
def reach():
    trainer = make_train(REACH)
    state0 = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    eval0 = jax.tree.map(np.asarray, trainer.evaluate(state0, jax.random.PRNGKey(123)))
    state, metrics, n_calls = _run(trainer)
    eval1 = jax.tree.map(np.asarray, trainer.evaluate(state, jax.random.PRNGKey(123)))
    return dict(trainer=trainer, state=state, metrics=metrics, n_calls=n_calls,
                eval0=eval0, eval1=eval1)  # fmt: skip


def test_ppo_solves_probe_reach(reach):
    r0 = float(reach["eval0"]["eval/episode_reward"][0])
    r1 = float(reach["eval1"]["eval/episode_reward"][0])
    # At init the mean action is ~0: per step 1 - E|t|^2/2 = 1 - 0.64/3 ~ 0.79 -> ~6.3 of 8.
    assert r0 < 0.85 * EP_LEN, r0
    assert r1 > 0.9 * EP_LEN, (r0, r1)
    assert float(reach["eval1"]["eval/episode_length"][0]) == EP_LEN
    m = reach["metrics"]
    assert np.all(m["health/finite_params"] == 1.0)
    assert m["train/reward_mean"][0, -1] > m["train/reward_mean"][0, 0]


def test_chunk_compiles_once(reach):
    assert reach["n_calls"] >= 3
    assert reach["trainer"].chunk._cache_size() == 1


# ------------------------------------------------------------------------------------------
# (c) vmapped seeds


@pytest.fixture(scope="module")
def two_seeds():
    trainer = make_train(dataclasses.replace(REACH, seeds=2, num_eval_envs=0))
    state, metrics, _ = _run(trainer)
    return state, metrics


def test_vmapped_seeds_differ_and_equal_solo_runs(reach, two_seeds):
    state2, m2 = two_seeds
    t2 = _train_metrics(m2)
    # The two seeds are different runs.
    assert not np.allclose(t2["train/reward_mean"][0], t2["train/reward_mean"][1])
    solo = reach["trainer"]  # the seeds=1 trainer of the same config (compiled already)
    for i in range(2):
        if i == 0:
            state1, m1 = reach["state"], reach["metrics"]
        else:
            # seed=1 alone: the seeds=1 config with seed=1 uses exactly this key.
            keys = make_train(dataclasses.replace(REACH, seed=1)).run_keys()
            np.testing.assert_array_equal(keys[0], jax.random.PRNGKey(1))
            state1, m1, _ = _run(solo, keys=keys)
        for k, v in _train_metrics(m1).items():
            np.testing.assert_allclose(t2[k][i], v[0], **_RUNS_TOL, err_msg=k)
        jax.tree.map(
            lambda a, b, i=i: np.testing.assert_allclose(a[i], b[0], **_RUNS_TOL),
            state2.policy_params,
            state1.policy_params,
        )
    assert solo.chunk._cache_size() == 1


# ------------------------------------------------------------------------------------------
# (e) LfD: K-means in the compiled chunk, ratio sweep vmapped; (f) ratio 0 == plain PPO


@pytest.fixture(scope="module")
def sweep(reach_demos):
    cfg = dataclasses.replace(SMALL, lfd=SMALL_LFD, lfd_sweep=(0.0, 0.3))
    trainer = make_train(cfg, demos=reach_demos)
    state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    text = trainer.chunk.lower(state, trainer.demos).as_text()
    state, metrics, _ = _run(trainer, demos=trainer.demos)
    return trainer, text, state, metrics


@pytest.fixture(scope="module")
def plain_small():
    trainer = make_train(SMALL)
    state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    text = trainer.chunk.lower(state, None).as_text()
    state, metrics, _ = _run(trainer)
    return trainer, text, state, metrics


def test_lfd_chunk_contains_kmeans_while_loops(sweep, plain_small):
    _, text, _, _ = sweep
    _, plain_text, _, _ = plain_small
    assert "while" in text
    # lax.scan also lowers to a while loop, so count: K-means' Lloyd while_loop and k-means++
    # fori_loop (observations and actions) add loops the plain PPO program does not have.
    assert text.count("stablehlo.while") >= plain_text.count("stablehlo.while") + 2
    assert "stablehlo.while" in plain_text


def test_lfd_sweep_is_one_vmapped_program(sweep, plain_small):
    trainer, _, _, m = sweep
    assert trainer.config.num_runs == 2
    np.testing.assert_allclose(trainer.run_ratios(), [0.0, 0.3])
    assert trainer.chunk._cache_size() == 1
    for k, v in m.items():
        assert v.shape == (2, SMALL.num_epochs), k
        if k.startswith(("train/", "lfd/")) and k not in (
            "train/episode_return",
            "train/episode_length",
        ):
            assert np.all(np.isfinite(v)), k
    np.testing.assert_array_equal(m["lfd/ratio"][0], 0.0)
    np.testing.assert_array_equal(m["lfd/sampled"][0], 0.0)
    np.testing.assert_array_equal(m["lfd/selected"][0], 0.0)
    np.testing.assert_allclose(m["lfd/ratio"][1], 0.3)
    # ratio 0.3 of |E| = 32 -> floor(9.6) = 9 demo frames sampled per epoch.
    np.testing.assert_array_equal(m["lfd/sampled"][1], 9.0)
    assert np.all(m["lfd/selected"][1] <= 9.0)
    # The ratio-0 member runs the same key as plain PPO: with D_p empty it matches it.
    _, _, _, mp = plain_small
    for k, v in _train_metrics(mp).items():
        # a few float32 ulps apart at most: the vmapped program fuses differently
        np.testing.assert_allclose(m[k][0], v[0], rtol=2e-6, atol=1e-6, err_msg=k)


def test_lfd_ratio_zero_compiles_plain_ppo(plain_small, reach_demos):
    """lfd.ratio=0 with demos given: make_train drops them and the chunk is plain PPO's program,
    text for text. (The ratio-0 member of a swept program is compared with plain PPO's numbers
    in test_lfd_sweep_is_one_vmapped_program.)"""
    cfg = dataclasses.replace(SMALL, lfd=dataclasses.replace(SMALL_LFD, ratio=0.0))
    trainer = make_train(cfg, demos=reach_demos)
    assert trainer.demos is None
    state = trainer.init_runs(trainer.run_keys(), trainer.run_ratios())
    assert trainer.chunk.lower(state, None).as_text() == plain_small[1]


class _CountingReach:
    """probe_reach that counts how often its ``reset`` and ``step`` are traced."""

    def __init__(self):
        from demoppo_jax import envs

        self.env, self.resets, self.steps = envs.make("probe_reach"), 0, 0

    def reset(self, rng):
        self.resets += 1
        return self.env.reset(rng)

    def step(self, state, action):
        self.steps += 1
        return self.env.step(state, action)

    def __getattr__(self, name):
        return getattr(self.env, name)


def test_init_and_eval_share_one_reset_program():
    """The MJX forward of a reset is the costliest part of a small program's compile: one
    batched reset of 2B envs gives the first states and the pool, in one program that init and
    eval share (num_eval_envs = num_envs), so neither their programs nor a second call compile
    it again; and those programs give what one fused program gives. The single env's reset and
    step are traced once per process, whichever program uses them (the wrapper's observation
    size included)."""
    from demoppo_jax import envs

    counting = _CountingReach()
    cfg = dataclasses.replace(SMALL, seeds=2, num_eval_envs=SMALL_PPO.num_envs)
    t = make_train(cfg, env=envs.TrainingEnv(counting, EP_LEN))
    keys, ratios = t.run_keys(), t.run_ratios()
    state = t.init_runs(keys, ratios)
    ev = t.evaluate(state, jax.random.PRNGKey(3))
    t.evaluate(state, jax.random.PRNGKey(4))
    assert t.resets._cache_size() == 1 and t.evaluate.stored._cache_size() == 1
    fused_init = jax.jit(jax.vmap(lambda k, r: t.init(k, r)))(keys, ratios)
    for a, b in zip(jax.tree.leaves(state), jax.tree.leaves(fused_init)):
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7)
    keys = jax.random.split(jax.random.PRNGKey(3), cfg.num_runs)
    fused_ev = jax.jit(jax.vmap(t.evaluate_one))(state.policy_params, state.normalizer, keys)
    for k in ev:
        np.testing.assert_allclose(ev[k], fused_ev[k], rtol=1e-6)

    # a chunk takes its epochs' reset pools from the same reset program, not from one of its own,
    # and trains as a chunk that refreshes them inside would
    assert t._pools_outside(state)
    n = cfg.chunk_epochs
    fused = jax.jit(jax.vmap(lambda ts: t.run_epochs(ts, None, n)))(state)
    new, m = t.chunk(jax.tree.map(jnp.copy, state), None)
    assert t.resets._cache_size() == 1 and t.chunk._cache_size() == 1
    scope = "collect/reset_pool/"  # the ops of a refresh's reset carry it (acting.unroll)
    assert scope not in t.chunk.lower(new, None).as_text(debug_info=True)
    assert scope in jax.jit(jax.vmap(lambda ts: t.run_epochs(ts, None, n))).lower(
        new).as_text(debug_info=True)  # fmt: skip
    np.testing.assert_array_equal(new.env_state.info["reset_rng"],
                                  fused[0].env_state.info["reset_rng"])  # fmt: skip
    for a, b in zip(jax.tree.leaves((new, m)), jax.tree.leaves(fused)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    assert (counting.resets, counting.steps) == (1, 1)


def test_a_program_without_compile_options_is_counted_once(monkeypatch):
    """Without compile options (as on a GPU) the store keeps no second, equal jit for nested
    calls: two equal jits share one cache, which ``_cache_size`` would count twice."""
    from demoppo_jax import programs

    monkeypatch.setattr(programs, "_cheap_compile", lambda: None)
    t = make_train(SMALL)
    t.initial_states(t._init_env_keys(t.run_keys()))
    assert t.resets.nested is t.resets.jitted
    assert t.resets._cache_size() == 1


def test_initial_states_are_the_two_resets_of_reset_keys():
    """``initial_states`` (one reset of 2B envs) gives ``reset``'s first states and pool as two
    separate B-env resets of its keys' 2nd and 3rd splits would (the keys of earlier commits)."""
    from demoppo_jax import envs

    w = envs.TrainingEnv(envs.make("probe_reach"), EP_LEN)
    keys = jax.random.split(jax.random.PRNGKey(5), 3)
    both = w.initial_states(keys)
    first, pool = jax.tree.map(lambda x: x[:3], both), jax.tree.map(lambda x: x[3:], both)
    k = jax.vmap(lambda k: jax.random.split(k, 3))(keys)
    np.testing.assert_array_equal(first.obs, w.inner_reset(k[:, 1]).obs)
    np.testing.assert_array_equal(pool.obs, w.inner_reset(k[:, 2]).obs)
    s = w.reset(keys)
    np.testing.assert_array_equal(s.obs, first.obs)
    np.testing.assert_array_equal(s.info["reset_pool"]["obs"], pool.obs)
    np.testing.assert_array_equal(s.info["reset_rng"], k[:, 0])


@pytest.mark.skipif(not _ON_CPU, reason="an env's CPU options: CPU programs")
def test_an_envs_cpu_compiler_options_reach_every_program_that_steps_it():
    """An env class's ``CPU_COMPILER_OPTIONS`` (JAKA's: no fusion emitters) are what the chunk,
    eval and demo-recording programs compile with, through any wrapper; other envs get None
    under the suite's XLA_FLAGS (which name every ``CPU_STEP_OPTIONS`` key). A real option with
    a value XLA refuses makes XLA name it, so each program shows it passed it."""
    from demoppo_jax import envs, recording
    from demoppo_jax.envs.probe import ProbeReach

    bad = {"xla_backend_optimization_level": "not-a-level"}

    class OptionReach(ProbeReach):
        CPU_COMPILER_OPTIONS = bad

    inner = OptionReach()
    wrapped = envs.TrainingEnv(inner, EP_LEN)
    assert envs.compiler_options(wrapped) == bad
    assert envs.compiler_options(envs.make("probe_reach")) is None
    jaka = envs.compiler_options(envs.make("jaka"))
    assert jaka == known_options({"xla_cpu_use_fusion_emitters": False})
    t = make_train(dataclasses.replace(SMALL, num_eval_envs=SMALL_PPO.num_envs), env=wrapped)
    state = t.init_runs(t.run_keys(), t.run_ratios())  # reset and init: the cheap options
    with pytest.raises(Exception, match="xla_backend_optimization_level"):
        t.chunk(state, None)
    with pytest.raises(Exception, match="xla_backend_optimization_level"):
        t.evaluate(state, jax.random.PRNGKey(0))
    rollout = recording._make_rollout(inner, lambda obs, k: obs, EP_LEN, inner.action_size)
    with pytest.raises(Exception, match="xla_backend_optimization_level"):
        rollout(jax.random.split(jax.random.PRNGKey(0), 2), jax.random.PRNGKey(1))


@pytest.mark.skipif(not _ON_CPU, reason="CPU options")
def test_cpu_step_options_for_narrow_programs_yield_to_xla_flags_and_an_envs_own(monkeypatch):
    """A CPU program that steps at most ``CPU_STEP_OPTIONS_MAX_ENVS`` envs gets
    ``CPU_STEP_OPTIONS``, a wider one (or one of unknown width) XLA's defaults, each less what
    XLA_FLAGS names (the suite's flags name both keys: its programs keep them); an env class's
    own options win, and its None drops an option. The trainer's chunk and eval programs ask
    for runs x their envs."""
    from demoppo_jax import envs, programs
    from demoppo_jax.envs.wrappers import CPU_STEP_OPTIONS, CPU_STEP_OPTIONS_MAX_ENVS

    probe = envs.make("probe_reach")
    monkeypatch.setenv("XLA_FLAGS", "")
    narrow = CPU_STEP_OPTIONS_MAX_ENVS
    assert envs.compiler_options(probe, narrow) == known_options(CPU_STEP_OPTIONS)
    assert envs.compiler_options(probe, narrow + 1) is None
    assert envs.compiler_options(probe) is None
    monkeypatch.setenv("XLA_FLAGS", "--xla_backend_optimization_level=0 --xla_dump_to=/tmp/x")
    expect = {k: v for k, v in CPU_STEP_OPTIONS.items() if k != "xla_backend_optimization_level"}
    assert envs.compiler_options(probe, narrow) == (known_options(expect) or None)

    class OwnReach(type(probe)):
        CPU_COMPILER_OPTIONS = {"xla_backend_optimization_level": 2}

    monkeypatch.setenv("XLA_FLAGS", "")
    wrapped = envs.TrainingEnv(OwnReach(), EP_LEN)
    assert envs.compiler_options(wrapped, narrow) == known_options(
        {**CPU_STEP_OPTIONS, "xla_backend_optimization_level": 2}
    )
    assert envs.compiler_options(wrapped, narrow + 1) == {"xla_backend_optimization_level": 2}
    OwnReach.CPU_COMPILER_OPTIONS = {"xla_backend_optimization_level": None}  # XLA's own level
    assert envs.compiler_options(wrapped, narrow) == (known_options(expect) or None)

    asked = []
    monkeypatch.setattr(programs, "compiler_options", lambda env, n=None: asked.append(n))
    cfg = dataclasses.replace(SMALL, seeds=3, num_eval_envs=2)
    t = make_train(cfg, env=envs.TrainingEnv(probe, EP_LEN))
    t.chunk, t.evaluate  # noqa: B018 - building the programs asks for their options
    assert sorted(asked) == sorted([3 * cfg.ppo.num_envs] * 2 + [3 * 2])


def test_options_this_xla_lacks_are_dropped_and_known_ones_kept():
    """jaxlib 0.11's CPU has no ``xla_cpu_use_fusion_emitters``: an option XLA does not have is
    dropped (a program compiled with it would fail), one it has keeps its value."""
    assert known_options(
        {"xla_no_such_option_here": True, "xla_backend_optimization_level": 0}
    ) == {"xla_backend_optimization_level": 0}
    assert known_options({"xla_backend_optimization_level": "not-a-level"}) == {
        "xla_backend_optimization_level": "not-a-level"
    }
    assert known_options({}) == {}


def test_programs_compiled_ahead_in_threads_train_alike():
    """``init_runs_ahead`` (the CLI's start) lowers the first chunk's program and the eval
    program from the abstract state while init runs in a thread, and compiles each in a thread
    of its own: the chunk and eval calls compile neither again, and the state, metrics and eval
    are bit for bit those of the same calls without it (``run_chunks`` compiles eval ahead too,
    once per state shape)."""
    import threading

    from demoppo_jax.loop import run_chunks

    cfg = dataclasses.replace(
        SMALL, num_eval_envs=SMALL_PPO.num_envs, total_steps=4 * SMALL_PPO.batch_size
    )
    compiles = []

    def on(event, _seconds, fun_name="", **_kw):
        if event == "/jax/core/compile/backend_compile_duration":
            compiles.append((fun_name, threading.current_thread() is threading.main_thread()))

    from demoppo_jax import executables

    # compile counts need compiles: neither cache may be on (an earlier test's programs)
    assert executables.directory() is None and not jax.config.jax_compilation_cache_dir, (
        jax.config.jax_compilation_cache_dir, executables.directory())
    jax.monitoring.register_event_duration_secs_listener(on)
    plain, ahead = make_train(cfg), make_train(cfg)
    state = ahead.init_runs_ahead(ahead.run_keys(), ahead.run_ratios())
    new, m = ahead.chunk(jax.tree.map(jnp.copy, state), None)
    ev = ahead.evaluate(new, jax.random.PRNGKey(5))
    assert [c for c in compiles if c[0] == "jit(fn_pools)"] == [("jit(fn_pools)", False)], compiles
    # in threads: the init and eval programs; here only the small key programs of the calls
    assert compiles.count(("jit(fn)", False)) == 2 and compiles.count(("jit(fn)", True)) == 2
    # the eval program compiled ahead already, the chunk's too: neither compiles again
    n = len(compiles)
    run_chunks(ahead, jax.tree.map(jnp.copy, new), start_chunk=1, num_chunks=2)
    assert not [c for c in compiles[n:] if c[0] in ("jit(fn)", "jit(fn_pools)")]

    s0 = plain.init_runs(plain.run_keys(), plain.run_ratios())
    new0, m0 = plain.chunk(jax.tree.map(jnp.copy, s0), None)
    ev0 = plain.evaluate(new0, jax.random.PRNGKey(5))
    for a, b in zip(jax.tree.leaves((state, new, m, ev)), jax.tree.leaves((s0, new0, m0, ev0))):
        np.testing.assert_array_equal(a, b)

"""Every registered env: resets, steps under jit through the training wrapper, stays finite,
has the declared sizes, keeps metrics keys stable, and truncates at its time limit."""

from __future__ import annotations

import types

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from demoppo_jax import envs
from demoppo_jax.envs.inmoov import InMoovReach
from demoppo_jax.envs.jaka import JakaPressButton
from demoppo_jax.envs.swimmer import Swimmer

NUM_ENVS, LENGTH, STEPS = 2, 3, 5


@pytest.mark.parametrize("name", envs.names())
def test_env_contract(name):
    env = envs.make(name)
    assert env.episode_length >= 1
    w = envs.TrainingEnv(env, LENGTH)

    @jax.jit
    def rollout(key):  # one compile per env: reset + scanned steps
        s = w.reset(jax.random.split(key, NUM_ENVS))
        keys0 = jax.tree.map(lambda x: x.shape, s.metrics)

        def f(s, k):
            a = jax.random.uniform(k, (NUM_ENVS, w.action_size), minval=-1.0, maxval=1.0)
            s = w.step(s, a)
            return s, (s.obs, s.reward, s.done, s.info["truncation"], s.info["final_obs"])

        final, out = jax.lax.scan(f, s, jax.random.split(key, STEPS))
        assert jax.tree.map(lambda x: x.shape, final.metrics) == keys0  # same metrics at reset/step
        return final, out

    final, (obs, rew, done, trunc, fobs) = rollout(jax.random.PRNGKey(1))
    assert obs.shape == (STEPS, NUM_ENVS, w.observation_size)
    assert env.observation_size == w.observation_size  # the raw env's (Brax's: from a trace)
    assert rew.shape == (STEPS, NUM_ENVS)
    for x in (obs, rew, fobs):
        assert np.all(np.isfinite(np.asarray(x))), name
    # Time limit: by step LENGTH every env has ended once (terminated or truncated).
    assert np.all(np.asarray(done[:LENGTH]).max(0) == 1.0), name
    assert np.all((np.asarray(trunc) == 1) <= (np.asarray(done) == 1))
    assert rollout._cache_size() == 1


def test_unknown_env_lists_valid_names():
    with pytest.raises(ValueError, match="valid names: .*hopper"):
        envs.make("hoper")


def test_unknown_override_key():
    with pytest.raises(ValueError, match="unknown config key"):
        envs.make("probe_reach", bogus=1)


def test_solver_budget_overrides():
    """``solver_iterations`` / ``ls_iterations`` set MJX's solver options; null keeps Brax's."""
    opt = envs.make("hopper").sys.opt
    assert (opt.iterations, opt.ls_iterations) == (4, 50)  # Brax's hopper (MuJoCo's line search)
    opt = envs.make("hopper", solver_iterations=1, ls_iterations=4).sys.opt
    assert (opt.iterations, opt.ls_iterations) == (1, 4)
    opt = envs.make("ant", ls_iterations=8).sys.opt
    assert (opt.iterations, opt.ls_iterations) == (1, 8)
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="ls_iterations must be an integer >= 1 or null"):
            envs.make("hopper", ls_iterations=bad)


def test_brax_envs_are_brax_classes_with_a_traced_observation_size():
    import brax.envs.hopper

    env = envs.make("hopper")
    assert isinstance(env, brax.envs.hopper.Hopper) and type(env).__name__ == "Hopper"
    assert env.observation_size == 11  # qpos[1:] (5) + qvel (6), not an un-jitted MJX reset
    assert "_obs_size" in vars(env)  # traced once, then cached


def _settings(env) -> dict:
    """Every attribute of ``env`` as a list of arrays (MuJoCo C models through their MJX
    copies), less the two that ``envs.make`` adds."""
    return {
        k: [np.asarray(x) for x in jax.tree.leaves(v)]
        for k, v in vars(env).items()
        if k not in ("episode_length", "env_name")
        and not isinstance(v, mujoco.MjModel | types.ModuleType)
    }


@pytest.mark.parametrize(
    "name, cls", [("jaka", JakaPressButton), ("inmoov", InMoovReach), ("swimmer", Swimmer)]
)
def test_robot_env_is_its_default_config(name, cls):
    """``envs.make(name)`` builds the same env as the constructor given ``default_config()``'s
    values, every attribute (reward weights, ranges, the MJX model) equal; the constructor has
    no defaults of its own (``test_registry_and_config`` of each robot's tests)."""
    cfg = envs.default_config(name)
    del cfg["episode_length"]  # the wrappers' (envs.make pops it)
    made, explicit = _settings(envs.make(name)), _settings(cls(**cfg))
    assert made.keys() == explicit.keys()
    for key in made:
        assert len(made[key]) == len(explicit[key]), key
        for a, b in zip(made[key], explicit[key]):
            np.testing.assert_array_equal(a, b, err_msg=key)
            assert a.dtype == b.dtype, key


def test_default_config_is_fresh():
    a = envs.default_config("hopper")
    a["episode_length"] = 1
    assert envs.default_config("hopper")["episode_length"] == 1000


def test_truncation_is_not_termination():
    """probe_reach never terminates: every done is a truncation, and final_obs is pre-reset."""
    w = envs.TrainingEnv(envs.make("probe_reach"), 2)
    s = w.reset(jax.random.split(jax.random.PRNGKey(0), 1))
    s1 = w.step(s, jnp.zeros((1, 2)))
    s2 = w.step(s1, jnp.zeros((1, 2)))
    assert float(s2.done[0]) == 1.0 and float(s2.info["truncation"][0]) == 1.0
    assert int(s2.info["steps"][0]) == 0 and float(s2.info["episode_length"][0]) == 2.0
    assert not np.allclose(np.asarray(s2.obs), np.asarray(s2.info["final_obs"]))


def test_wrapper_state_keys_are_the_checkpoint_format():
    """The env state is saved whole in every checkpoint: a new key in it makes older run dirs
    unrestorable (resume=, evaluate, warm starts), so extra per-step outputs stay out of it
    (as ``step_diverged``'s flags do). Changing this set needs a checkpoint migration."""
    w = envs.TrainingEnv(envs.make("probe_reach"), 2)
    s = w.reset(jax.random.split(jax.random.PRNGKey(0), 1))
    own = {"reset_rng", "reset_pool", "steps", "truncation", "final_obs", "episode_return",
           "episode_length"}  # fmt: skip
    assert set(s.info) - set(envs.make("probe_reach").reset(jax.random.PRNGKey(0)).info) == own
    s1, diverged = w.step_diverged(s, jnp.zeros((1, 2)))
    assert jax.tree.structure(s1) == jax.tree.structure(s) and float(diverged[0]) == 0.0


def test_strong_and_where_batch():
    """strong drops weak types only; where_batch picks whole rows by a [B] mask."""
    from demoppo_jax.envs.wrappers import strong, where_batch

    weak = jnp.asarray(2.0)  # from a Python scalar: weakly typed
    assert weak.weak_type
    s = strong(weak)
    assert not s.weak_type and s.dtype == jnp.float32 and float(s) == 2.0
    assert strong(3) == 3 and strong(None) is None  # non-arrays as they are
    x = jnp.arange(6.0).reshape(3, 2)
    y = -jnp.ones((3, 2))
    got = where_batch(jnp.array([True, False, True]), x, y)
    np.testing.assert_array_equal(np.asarray(got), [[0.0, 1.0], [-1.0, -1.0], [4.0, 5.0]])
    got = where_batch(jnp.array([False, True]), jnp.ones((2, 2, 2)), jnp.zeros((2, 2, 2)))
    np.testing.assert_array_equal(np.asarray(got).sum(axis=(1, 2)), [0.0, 4.0])


_RENDER_XML = """
<mujoco>
  <worldbody>
    <camera name="top" pos="0 0 3"/>
    <body name="cart" pos="0 0 0.5">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <geom type="sphere" size="0.1"/>
    </body>
    <body name="ball" mocap="true" pos="0 0 0"><geom type="sphere" size="0.05"/></body>
  </worldbody>
</mujoco>
"""


def test_rendering_states():
    """posed/from_mjx: joint and mocap positions land in MjData, forward kinematics run."""
    import mujoco
    from mujoco import mjx

    from demoppo_jax.envs import rendering

    m = mujoco.MjModel.from_xml_string(_RENDER_XML)
    d = rendering.posed(m, [0.3], {"ball": (1.0, 2.0, 3.0)})  # only the first joint set
    np.testing.assert_allclose(d.xpos[m.body("cart").id], [0.3, 0.0, 0.5])
    np.testing.assert_allclose(d.xpos[m.body("ball").id], [1.0, 2.0, 3.0])
    ref = rendering.posed(m)  # reference pose: qpos0 = 0
    np.testing.assert_allclose(ref.xpos[m.body("cart").id], [0.0, 0.0, 0.5])

    s = mjx.make_data(m).replace(
        qpos=jnp.array([0.1, -0.2]),
        qvel=jnp.array([1.0, 2.0]),
        mocap_pos=jnp.array([[0.0, 0.5, 0.0]]),
    )
    d = rendering.from_mjx(m, s)
    np.testing.assert_allclose(d.xpos[m.body("cart").id], [0.1, -0.2, 0.5], atol=1e-6)
    np.testing.assert_allclose(d.qvel, [1.0, 2.0])
    np.testing.assert_allclose(d.xpos[m.body("ball").id], [0.0, 0.5, 0.0])
    assert rendering.from_mjx(m, s, d) is d  # an MjData given is filled in place


def test_rendering_frames():
    """One frame per MjData, of the renderer's size; needs MUJOCO_GL=egl/osmesa headless."""
    import mujoco

    from demoppo_jax.envs import rendering

    m = mujoco.MjModel.from_xml_string(_RENDER_XML)
    datas = [rendering.posed(m), rendering.posed(m, [0.5, 0.5])]
    ok, why = rendering.available()
    if not ok:
        pytest.skip(f"no MuJoCo renderer: {why}")
    try:
        frames = rendering.render(m, datas, 24, 32, "top")
    except Exception as e:  # no OpenGL context (MUJOCO_GL=egl or osmesa)
        pytest.skip(f"no MuJoCo renderer: {e}")
    assert [f.shape for f in frames] == [(24, 32, 3)] * 2 and frames[0].dtype == np.uint8
    assert not np.array_equal(frames[0], frames[1])  # the cart moved

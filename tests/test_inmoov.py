"""InMoov MJX env: model structure, forward kinematics vs ROBOTS.md, env contract, reward.

MJX compiles slowly on CPU, so the whole module shares one batched, jitted reset and step
(``fns`` fixture); everything else runs on the plain MuJoCo model.
"""

from __future__ import annotations

import inspect

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from demoppo_jax import envs
from demoppo_jax.envs.inmoov import constants as C
from demoppo_jax.envs.inmoov.reach import InMoovReach
from demoppo_jax.envs.registry import default_config, make, names

B = 6  # batch size of the shared compiled functions


@pytest.fixture(scope="module")
def mj_model():
    return mujoco.MjModel.from_xml_path(C.SCENE_XML)


@pytest.fixture(scope="module")
def env():
    return make("inmoov")


@pytest.fixture(scope="module")
def fns(env):
    return jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))


@pytest.fixture(scope="module")
def reset_state(fns):
    reset, _ = fns
    return reset(jax.random.split(jax.random.PRNGKey(0), B))


def _hold_action(env):
    """The action whose servo targets are the zero pose."""
    lo, hi = env.mj_model.actuator_ctrlrange.T
    return jnp.asarray(2.0 * (0.0 - lo) / (hi - lo) - 1.0, jnp.float32)


def _kinematics(m, qpos=None):
    d = mujoco.MjData(m)
    if qpos is not None:
        d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    return d


# -- registry and config -------------------------------------------------------------------


def test_registry_and_config(env):
    assert "inmoov" in names()
    cfg = default_config("inmoov")
    assert cfg["episode_length"] == 1000
    fresh = envs.inmoov.default_config()
    fresh["target_range"][0] = 9.0
    assert envs.inmoov.default_config()["target_range"][0] == 0.05  # fresh dict every call
    # default_config() is the one place a default lives: no constructor keyword has its own
    params = inspect.signature(InMoovReach.__init__).parameters
    assert list(params) == ["self", "xml_path", "overrides"], list(params)
    assert params["overrides"].kind is inspect.Parameter.VAR_KEYWORD
    with pytest.raises(ValueError, match=r"unknown config key\(s\) \['n_frame'\] .*'n_frames'"):
        InMoovReach(n_frame=2)
    assert env.episode_length == 1000
    assert (env.observation_size, env.action_size, env.backend) == (109, 53, "mjx")
    assert env.dt == pytest.approx(0.02)


# -- model ---------------------------------------------------------------------------------


def test_model_structure(mj_model):
    robot = mujoco.MjModel.from_xml_path(C.ROBOT_XML)  # the robot file opens on its own
    assert (robot.njnt, robot.nu, robot.npair) == (53, 53, 0)
    m = mj_model
    assert (m.njnt, m.nu, m.nv, m.npair) == (53, 53, 53, 1)
    jnames = tuple(m.joint(i).name for i in range(m.njnt))
    assert jnames == C.JOINT_NAMES
    assert np.all(m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE) and np.all(m.jnt_limited == 1)
    assert np.all(m.jnt_range[:, 0] < m.jnt_range[:, 1])
    np.testing.assert_allclose(m.jnt_range[m.joint("left_bicep").id], [-np.pi / 2, 0], atol=1e-6)
    # position servos on every joint, ctrlrange = joint range
    assert tuple(m.actuator(i).name for i in range(m.nu)) == jnames
    np.testing.assert_array_equal(m.actuator_trnid[:, 0], np.arange(53))
    np.testing.assert_allclose(m.actuator_ctrlrange, m.jnt_range, atol=1e-6)
    kp = m.actuator_gainprm[:, 0]
    np.testing.assert_allclose(m.actuator_biasprm[:, 1], -kp)
    hands = [jnames.index(j) for j in C.RIGHT_HAND_JOINTS + C.LEFT_HAND_JOINTS]
    body = [jnames.index(j) for j in C.TORSO_JOINTS + C.RIGHT_ARM_JOINTS + C.LEFT_ARM_JOINTS]
    assert np.all((kp[hands] >= 5) & (kp[hands] <= 50))
    assert np.all((kp[body] >= 50) & (kp[body] <= 300))
    assert np.all((m.dof_armature >= 0.01) & (m.dof_armature <= 0.1))
    assert np.all((m.dof_damping >= 0.5) & (m.dof_damping <= 2.0))
    # MJX-friendly options: no collisions except the explicit fingertip-tomato pair
    assert 1 <= m.opt.iterations <= 2 and 4 <= m.opt.ls_iterations <= 6
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    pair = {m.geom(m.pair_geom1[0]).name, m.geom(m.pair_geom2[0]).name}
    assert pair == {C.TIP_GEOM, C.TOMATO_GEOM}
    assert m.numeric("max_contact_points").data[0] == 1
    moving = m.geom_bodyid > m.body("inmoov").id
    allowed = {int(t) for t in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE)}
    allowed.add(int(mujoco.mjtGeom.mjGEOM_BOX))
    assert set(m.geom_type[moving]) <= allowed  # primitives only
    # plausible masses (kg)
    mass = {b: m.body_mass[m.body(b).id] for b in ("torso", "right_bicep", "right_forearm")}
    assert mass == pytest.approx({"torso": 5.0, "right_bicep": 0.8, "right_forearm": 0.6})
    assert m.body_mass[m.body("right_hand").id] == pytest.approx(0.3)
    assert m.body_subtreemass[m.body("head").id] == pytest.approx(1.5, abs=0.05)
    fingers = [m.joint(j).bodyid for j in C.RIGHT_HAND_JOINTS + C.LEFT_HAND_JOINTS]
    assert np.all((m.body_mass[fingers] >= 0.01) & (m.body_mass[fingers] <= 0.02))


def test_forward_kinematics_zero_pose(mj_model):
    """ROBOTS.md reference positions at q = 0 (T-pose)."""
    m = mj_model
    d = _kinematics(m)
    anchor = lambda j: d.xanchor[m.joint(j).id]  # noqa: E731
    np.testing.assert_allclose(anchor("waist_rotate"), [0, 0, C.WAIST_ROTATE_Z], atol=1e-6)
    np.testing.assert_allclose(anchor("waist_lean"), [0, 0, C.WAIST_LEAN_Z], atol=1e-6)
    np.testing.assert_allclose(d.xaxis[m.joint("waist_rotate").id], [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(anchor("right_shoulder_side"), C.RIGHT_SHOULDER_POS, atol=1e-6)
    np.testing.assert_allclose(anchor("left_shoulder_side"), C.LEFT_SHOULDER_POS, atol=1e-6)
    assert anchor("head_tilt")[2] == pytest.approx(C.HEAD_TILT_Z, abs=1e-3)
    tip = d.site_xpos[m.site(C.TIP_SITE).id]
    err = np.linalg.norm(tip - np.asarray(C.INDEX_TIP_ZERO_POS))
    print(f"index fingertip at q=0: {np.round(tip, 4)}, {1e3 * err:.1f} mm from ROBOTS.md")
    assert err < 0.005
    # shoulder -> fingertip about 0.82 m, arms stretched sideways
    assert np.linalg.norm(tip - anchor("right_shoulder_side")) == pytest.approx(0.82, abs=0.01)
    # the left arm is the x-mirror of the right one
    left = d.xpos[m.body("left_index3").id]
    right = d.xpos[m.body("right_index3").id]
    np.testing.assert_allclose(left, right * [-1, 1, 1], atol=1e-6)
    g = m.geom("cranium").id
    assert d.geom_xpos[g][2] + m.geom_size[g][2] == pytest.approx(C.SKULL_TOP_Z, abs=0.01)


def test_reach_pose_touches_tomato(mj_model):
    m = mj_model
    qpos = m.qpos0.copy()
    for name, value in C.REACH_POSE.items():
        j = m.joint(name).id
        assert m.jnt_range[j, 0] <= value <= m.jnt_range[j, 1]
        qpos[m.jnt_qposadr[j]] = value
    d = _kinematics(m, qpos)
    tip = d.site_xpos[m.site(C.TIP_SITE).id]
    assert np.linalg.norm(tip - np.asarray(C.TOMATO_POS)) < 0.005


# -- env (MJX) -----------------------------------------------------------------------------


def test_reset_step_contract(env, fns, reset_state, mj_model):
    _, step = fns
    s0 = reset_state
    s1 = step(s0, jnp.zeros((B, env.action_size)))
    assert jax.tree.structure(s0) == jax.tree.structure(s1)
    aval = lambda x: (x.shape, x.dtype, getattr(x, "weak_type", False))  # noqa: E731
    assert jax.tree.map(aval, s0) == jax.tree.map(aval, s1)  # no weak-type recompiles
    assert s0.obs.shape == (B, 109) and s0.obs.dtype == jnp.float32
    terms = {"reward_distance", "reward_bonus", "reward_contact"}
    assert set(s0.metrics) == set(s1.metrics) >= terms
    assert not np.any(s0.done) and not np.any(s1.done)
    np.testing.assert_array_equal(s0.reward, 0.0)
    # MJX kinematics agree with MuJoCo at the initial pose; the tomato is randomised in range
    tip_mj = _kinematics(mj_model).site_xpos[mj_model.site(C.TIP_SITE).id]
    tip, target = jax.vmap(env.tip_and_target)(s0.pipeline_state)
    np.testing.assert_allclose(tip, np.broadcast_to(tip_mj, (B, 3)), atol=1e-4)
    offset = np.asarray(target) - np.asarray(C.TOMATO_POS)
    assert np.all(np.abs(offset) <= 0.05 + 1e-6) and np.unique(offset[:, 0]).size == B
    np.testing.assert_allclose(s0.obs[:, -3:], tip - target, atol=1e-6)


def test_reward_rises_as_tip_approaches(env, fns, reset_state):
    """Tomato placed ever closer ahead of the fingertip: reward increases, bonus, contact."""
    _, step = fns
    data = reset_state.pipeline_state
    tip = data.site_xpos[:, env.tip_site_id]
    ahead = tip - data.xpos[:, env.mj_model.body("right_index3").id]  # along the finger
    ahead = ahead / jnp.linalg.norm(ahead, axis=-1, keepdims=True)
    gaps = jnp.asarray([0.6, 0.4, 0.2, 0.08, 0.05, 0.02])[:, None]  # 0.02: overlaps the tip
    targets = (tip + gaps * ahead)[:, None]
    state = reset_state.replace(pipeline_state=data.replace(mocap_pos=targets))
    s1 = step(state, jnp.broadcast_to(_hold_action(env), (B, env.action_size)))
    r, mt = np.asarray(s1.reward), {k: np.asarray(v) for k, v in s1.metrics.items()}
    print("distance", np.round(mt["distance"], 3), "reward", np.round(r, 3))
    assert np.all(np.diff(r) > 0)
    np.testing.assert_allclose(r, mt["reward_distance"] + mt["reward_bonus"] + mt["reward_contact"])
    np.testing.assert_allclose(mt["reward_distance"], -mt["distance"], rtol=1e-6)
    np.testing.assert_array_equal(mt["reward_bonus"] > 0, mt["distance"] < 0.1)
    np.testing.assert_array_equal(mt["contact"], [0, 0, 0, 0, 0, 1])
    np.testing.assert_array_equal(mt["reward_contact"], mt["contact"])


def test_random_rollout_stays_finite(env, fns, reset_state):
    _, step = fns
    state, key = reset_state, jax.random.PRNGKey(1)
    lo, hi = env.mj_model.jnt_range.T
    for _ in range(50):
        key, sub = jax.random.split(key)
        state = step(state, jax.random.uniform(sub, (B, env.action_size), minval=-1, maxval=1))
        assert np.all(np.isfinite(state.obs)) and np.all(np.isfinite(state.reward))
    qpos = np.asarray(state.pipeline_state.qpos)
    assert np.all(qpos >= lo - 0.1) and np.all(qpos <= hi + 0.1)  # soft joint limits hold
    assert np.abs(np.asarray(state.pipeline_state.qvel)).max() < 100.0
    assert np.all(np.asarray(state.metrics["distance"]) < 2.0)

"""JAKA Zu 7 press-the-button env (``envs.jaka``): model, kinematics, reward, contacts, rollouts.

MJX compiles slowly on CPU, so one env and one jit(vmap(reset)) / jit(vmap(step)) pair (batch
B, never another batch size) are shared by every test.
"""

from __future__ import annotations

import copy
import inspect

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx
from mujoco.mjx._src import collision_driver

import demoppo_jax.envs.jaka as jaka
from demoppo_jax.envs import registry
from demoppo_jax.envs.jaka import constants as C

B = 4  # batch size of every jitted call (one compile each)
FK_TOL = 0.003  # m

# Joint targets (found by IK on the model) that put the tool tip 0.1 m above / 0.012 m into the
# top of a button at (0.1, 0.45, 0), pointing down.
Q_ABOVE = (1.1, 0.4905, -1.1366, -0.9247, -1.5708, 0.1419)
Q_PRESS = (1.1, 0.2589, -1.057, -0.7728, -1.5708, 0.1419)
BUTTON_AT = (0.1, 0.45, 0.0)


@pytest.fixture(scope="module")
def env():  # joint-space actions: the tests drive the arm through known joint targets
    return registry.make("jaka", control="joint")


@pytest.fixture(scope="module")
def fns(env):
    return jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))


@pytest.fixture(scope="module")
def state0(fns):
    reset, _ = fns
    return reset(jax.random.split(jax.random.PRNGKey(0), B))


def _set(state, i, *, qpos=None, ctrl=None, obstacle=None, button=None):
    """Returns ``state`` with env i's arm pose / obstacle position / button position replaced."""
    ps, info = state.pipeline_state, dict(state.info)
    if qpos is not None:
        ps = ps.replace(qpos=ps.qpos.at[i, :6].set(jnp.asarray(qpos, jnp.float32)))
    if ctrl is not None:
        ps = ps.replace(ctrl=ps.ctrl.at[i].set(jnp.asarray(ctrl, jnp.float32)))
    if obstacle is not None:
        ps = ps.replace(mocap_pos=ps.mocap_pos.at[i, 0].set(jnp.asarray(obstacle, jnp.float32)))
    if button is not None:
        info["button_pos"] = info["button_pos"].at[i].set(jnp.asarray(button, jnp.float32))
    return state.replace(pipeline_state=ps, info=info)


def test_model_structure(env):
    for path in (C.ROBOT_XML, C.SCENE_XML):
        mujoco.MjModel.from_xml_path(str(path))  # opens in MuJoCo (and hence its viewer)
    m = env.mj_model
    hinges = [
        m.joint(j).name for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    ]
    assert tuple(hinges) == C.JOINTS  # 6 arm joints (+ the button cap's slide joint)
    assert m.njnt == 7 and m.joint(C.BUTTON_JOINT).type == mujoco.mjtJoint.mjJNT_SLIDE
    assert m.nu == 6 and env.action_size == 6
    for i, name in enumerate(C.JOINTS):
        np.testing.assert_allclose(m.joint(name).range, C.JOINT_RANGES[i])
        np.testing.assert_allclose(m.actuator(C.ACTUATORS[i]).ctrlrange, C.JOINT_RANGES[i])
        np.testing.assert_allclose(m.joint(name).axis, (0, 0, 1))
    arm_mass = sum(m.body(f"link{i}").mass[0] for i in range(1, 7))
    assert 20.0 < arm_mass + m.body(C.BASE_BODY).mass[0] < 30.0  # a ~22 kg cobot
    assert mujoco.mjtGeom.mjGEOM_MESH not in set(m.geom_type)
    # MJX-fast options: few iterations, no Euler damping, a contact cap
    assert m.opt.iterations <= 4 and m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    assert m.numeric("max_contact_points").data[0] > 0
    # only arm-obstacle, arm-floor and tool-button pairs are collision candidates
    pairs = {
        frozenset((m.geom(g1).name, m.geom(g2).name))
        for g1, g2, _ in collision_driver.geom_pairs(m)
    }
    expected = {frozenset((g, o)) for g in C.ARM_GEOMS for o in (C.OBSTACLE_GEOM, "floor")}
    expected.add(frozenset((C.TOOL_GEOM, C.BUTTON_CAP_GEOM)))
    assert pairs == expected
    assert isinstance(env.sys, mjx.Model)


def _fk_errors(m, d) -> dict[str, float]:
    """|FK - reference| (m) at the zero pose, in the base frame."""
    base = d.xpos[m.body(C.BASE_BODY).id]
    errs = {}
    for name, ref in C.FK_ZERO.items():
        if name == "flange":
            pos = d.site_xpos[m.site(C.FLANGE_SITE).id]
        else:
            pos = d.xanchor[m.joint(name).id]
        errs[name] = float(np.linalg.norm(np.asarray(pos) - base - np.asarray(ref)))
    return errs


def test_forward_kinematics_zero_pose(env):
    m = env.mj_model
    d = mujoco.MjData(m)  # qpos0 = 0
    mujoco.mj_kinematics(m, d)
    errs = _fk_errors(m, d)
    assert max(errs.values()) < FK_TOL, {k: f"{v * 1e3:.2f} mm" for k, v in errs.items()}


def test_mjx_kinematics_match_mujoco(env, state0):
    """MJX (reset state of env 0, random pose and button) agrees with MuJoCo's kinematics."""
    m = copy.deepcopy(env.mj_model)
    ps = jax.tree.map(lambda x: np.asarray(x[0]), state0.pipeline_state)
    m.body_pos[m.body(C.BUTTON_BODY).id] = np.asarray(state0.info["button_pos"][0])
    d = mujoco.MjData(m)
    d.qpos[:], d.mocap_pos[:] = ps.qpos, ps.mocap_pos
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(ps.xanchor, d.xanchor, atol=1e-4)
    np.testing.assert_allclose(ps.site_xpos, d.site_xpos, atol=1e-4)
    np.testing.assert_allclose(ps.xpos, d.xpos, atol=1e-4)  # incl. button and obstacle


def test_registry_and_config(env):
    assert "jaka" in registry.names()
    cfg = jaka.default_config()
    assert cfg["episode_length"] == 2000 and env.episode_length == 2000
    cfg["contact_weight"] = -1.0
    cfg["button_x_range"].append(9)
    assert jaka.default_config()["contact_weight"] == 10.0  # a fresh dict every call
    assert jaka.default_config()["button_x_range"] == [-0.2, 0.2]
    # default_config() is the one place a default lives: the constructor takes overrides of
    # its keys and has no keyword defaults of its own (xml_path aside) that could drift from it
    params = inspect.signature(jaka.JakaPressButton.__init__).parameters
    assert list(params) == ["self", "xml_path", "overrides"], list(params)
    assert params["overrides"].kind is inspect.Parameter.VAR_KEYWORD
    fresh = jaka.default_config()
    del fresh["episode_length"]
    jaka.factory(**fresh)  # every other key is an override
    valid = r"valid keys: \[.*'contact_weight'"
    with pytest.raises(ValueError, match=r"unknown config key\(s\) \['no_such_key'\] .*" + valid):
        jaka.JakaPressButton(no_such_key=1)
    with pytest.raises(ValueError, match="episode_length goes to envs.make"):
        jaka.JakaPressButton(episode_length=100)  # the wrappers' key: envs.make pops it
    with pytest.raises(ValueError, match="unknown config key"):
        registry.make("jaka", no_such_key=1)


def test_reset_step_structure(env):
    key = jax.random.PRNGKey(1)
    s0 = jax.eval_shape(env.reset, key)
    s1 = jax.eval_shape(env.step, s0, jax.ShapeDtypeStruct((6,), jnp.float32))
    assert jax.tree.structure(s0) == jax.tree.structure(s1)
    for a, b in zip(jax.tree.leaves(s0), jax.tree.leaves(s1), strict=True):
        assert (a.shape, a.dtype, a.weak_type) == (b.shape, b.dtype, b.weak_type)
    assert s0.obs.shape == (env.observation_size,) == (32,)  # 26 + the 6 link clearances
    assert s0.obs.dtype == s0.reward.dtype == s0.done.dtype == jnp.float32
    assert set(s0.metrics) >= {"reward_dist", "reward_obstacle", "reward_contact", "reward_press"}


def test_reward_improves_as_tool_approaches(env, fns, state0):
    kw = env._reward_kw  # noqa: SLF001 - the env's own weights
    dists = jnp.array([1.0, 0.6, 0.41, 0.39, 0.2, 0.1, 0.05, 0.02])
    far = jnp.full_like(dists, 1.0)
    zero, clear = jnp.zeros_like(dists), jnp.ones((6,))
    terms = jaka.reward_terms(dists, far, zero, zero, clear, **kw)
    r = np.asarray(terms["reward_dist"])
    assert np.all(np.diff(r) > 0), r
    near_t = jaka.reward_terms(jnp.float32(0.4 - 1e-4), 1.0, 0.0, 0.0, clear, **kw)["reward_dist"]
    far_t = jaka.reward_terms(jnp.float32(0.4 + 1e-4), 1.0, 0.0, 0.0, clear, **kw)["reward_dist"]
    assert abs(float(near_t - far_t)) < 1e-3  # continuous at the threshold
    # in the simulator: same arm pose, button placed ever closer below the tool tip
    _, step = fns
    tool = np.asarray(state0.pipeline_state.site_xpos[0, env._tool_site])  # noqa: SLF001
    q0, c0 = state0.pipeline_state.qpos[0, :6], state0.pipeline_state.ctrl[0]
    s = state0
    for i, h in enumerate((0.8, 0.5, 0.3, 0.15)):  # tool height above the cap top (m)
        # the cap top sits 0.04 m above the button's base; the obstacle is far away
        button = (tool[0], tool[1], tool[2] - 0.04 - h)
        s = _set(s, i, qpos=q0, ctrl=c0, obstacle=(-1.0, 0.5, C.OBSTACLE_HEIGHT), button=button)
    s1 = step(s, jnp.zeros((B, 6)))
    d = np.asarray(s1.metrics["dist"])
    assert np.all(np.diff(d) < 0), d
    assert np.all(np.diff(np.asarray(s1.metrics["reward_dist"])) > 0)
    assert np.all(np.diff(np.asarray(s1.reward)) > 0)


def test_obstacle_contact_detected_and_penalised(env, fns, state0):
    _, step = fns
    m = env.mj_model
    s = state0
    for i, geom in enumerate(("forearm", "upper_arm", "tool_tip")):
        on_arm = np.asarray(state0.pipeline_state.geom_xpos[i, m.geom(geom).id])
        s = _set(s, i, obstacle=on_arm)  # the obstacle's axis through an arm link
    s = _set(s, 3, obstacle=(-1.0, 0.5, C.OBSTACLE_HEIGHT))  # far from the arm
    s1 = step(s, jnp.zeros((B, 6)))
    n = np.asarray(s1.metrics["contacts"])
    assert np.all(n[:3] >= 1) and n[3] == 0, n
    np.testing.assert_array_equal(s1.metrics["touching"], [1, 1, 1, 0])
    kw = env._reward_kw  # noqa: SLF001
    np.testing.assert_allclose(s1.metrics["reward_contact"], -kw["contact_weight"] * n)
    assert np.all(np.asarray(s1.metrics["reward_contact"])[:3] < 0)
    # the touching links have negative clearance and cost the full clearance weight
    clear = np.asarray(s1.metrics["clearance"])
    assert np.all(clear[:3] < 0) and clear[3] > kw["clearance_margin"], clear
    r_clear = np.asarray(s1.metrics["reward_clearance"])
    assert np.all(r_clear[:3] <= -kw["clearance_weight"]) and r_clear[3] == 0.0, r_clear


def test_segment_distance_by_hand():
    sd = jaka.segment_distance
    f = lambda *p: float(sd(*(jnp.asarray(x, jnp.float32) for x in p)))  # noqa: E731
    # perpendicular, crossing above one another 0.3 apart
    assert f((-1, 0, 0), (1, 0, 0), (0, -1, 0.3), (0, 1, 0.3)) == pytest.approx(0.3, abs=1e-6)
    # parallel, overlapping in x, 0.2 apart; end to end along a line (gap 0.5)
    assert f((0, 0, 0), (1, 0, 0), (0.5, 0.2, 0), (2, 0.2, 0)) == pytest.approx(0.2, abs=1e-6)
    assert f((0, 0, 0), (1, 0, 0), (1.5, 0, 0), (3, 0, 0)) == pytest.approx(0.5, abs=1e-6)
    # a point (sphere) beyond a segment's end, and beside its middle
    assert f((3, 4, 0), (3, 4, 0), (0, 0, 0), (0, 0, 1)) == pytest.approx(5.0, abs=1e-6)
    assert f((0, 0, 0), (0, 0, 2), (0.4, 0, 1), (0.4, 0, 1)) == pytest.approx(0.4, abs=1e-6)


def test_clearance_term_by_hand(env):
    kw = {**env._reward_kw, "clearance_weight": 10.0, "clearance_margin": 0.1}  # noqa: SLF001
    clear = jnp.array([0.2, 0.05, 0.0, -0.02, 0.1, 1.0])  # per link (m)
    terms = jaka.reward_terms(jnp.float32(1.0), 1.0, 0.0, 0.0, clear, **kw)
    # (0.1 - c) / 0.1 clipped to [0, 1], squared: 0, 0.25, 1, 1, 0, 0
    assert float(terms["reward_clearance"]) == pytest.approx(-10.0 * 2.25, rel=1e-6)


def test_link_clearances_match_mujoco(env):
    """Each link's clearance equals MuJoCo's mj_geomDistance (min over the link's geoms)."""
    m, rng = env.mj_model, np.random.default_rng(3)
    clear = jax.jit(env.link_clearances)
    for i, geom in enumerate(("upper_arm", "forearm", "tool_tip", "wrist2")):
        d = mujoco.MjData(m)
        d.qpos[:6] = rng.uniform(-1.5, 1.5, 6)
        mujoco.mj_kinematics(m, d)
        d.mocap_pos[0] = d.geom_xpos[m.geom(geom).id] + rng.normal(0.0, 0.08, 3)
        mujoco.mj_kinematics(m, d)
        ref = np.full(len(C.ARM_LINKS), np.inf)
        for g in C.ARM_GEOMS:
            gid = m.geom(g).id
            dist = mujoco.mj_geomDistance(m, d, gid, m.geom(C.OBSTACLE_GEOM).id, 10.0, None)
            link = C.ARM_LINKS.index(m.body(m.geom_bodyid[gid]).name)
            ref[link] = min(ref[link], dist)
        np.testing.assert_allclose(clear(mjx.put_data(m, d)), ref, atol=1e-5)
        assert i > 1 or ref.min() < 0.1  # the obstacle sits at a link: some link is near it


def test_original_observation_and_reward_remain_available():
    env = registry.make("jaka", clearance_obs=False, clearance_weight=0.0)
    assert env.observation_size == 26  # the shipped policies' (their policy.json names these)
    with pytest.raises(ValueError, match="clearance_margin must be > 0"):
        registry.make("jaka", clearance_margin=0.0)


def test_button_press(env, fns, state0):
    _, step = fns
    s = state0
    for i in range(B):
        s = _set(
            s,
            i,
            qpos=Q_ABOVE,
            ctrl=Q_ABOVE,
            obstacle=(-1.0, 0.3, C.OBSTACLE_HEIGHT),
            button=BUTTON_AT,
        )
    target = jnp.asarray(Q_PRESS, jnp.float32)
    pressed_at = None
    for t in range(60):
        a = jnp.clip((target - s.pipeline_state.ctrl) / env._action_scale, -1, 1)  # noqa: SLF001
        a = a.at[1:].set(0.0)  # env 0 presses, the others hold the pose above the button
        s = step(s, a)
        if pressed_at is None and float(s.metrics["pressed"][0]) > 0:
            pressed_at = t
    assert pressed_at is not None, "the button was not pressed"
    assert float(s.metrics["reward_press"][0]) > 0 and float(s.metrics["dist"][0]) < 0.03
    assert np.all(np.asarray(s.metrics["pressed"][1:]) == 0)
    assert float(s.reward[0]) > float(s.reward[1])


def test_random_rollout_finite_and_obstacle_bounces(env, fns):
    reset, step = fns
    s = reset(jax.random.split(jax.random.PRNGKey(7), B))
    # env 0: obstacle next to the +x limit, moving towards it -> must turn around
    hi = 1.0
    s = _set(s, 0, obstacle=(hi - 0.001, 0.45, C.OBSTACLE_HEIGHT))
    s = s.replace(info={**s.info, "obstacle_dir": s.info["obstacle_dir"].at[0].set(1.0)})
    key = jax.random.PRNGKey(8)
    for t in range(150):
        key, k = jax.random.split(key)
        s = step(s, jax.random.uniform(k, (B, 6), minval=-1.0, maxval=1.0))
        if t == 1:
            assert float(s.info["obstacle_dir"][0]) == -1.0
            assert float(s.pipeline_state.mocap_pos[0, 0, 0]) <= hi
    for x in (s.obs, s.reward, s.pipeline_state.qpos, s.pipeline_state.qvel):
        assert bool(jnp.all(jnp.isfinite(x)))
    assert np.all(np.abs(np.asarray(s.pipeline_state.mocap_pos[:, 0, 0])) <= hi + 1e-6)
    assert np.all(np.asarray(s.done) == 0)
    assert float(jnp.abs(s.pipeline_state.qvel[:, :6]).max()) < 20.0


# joint targets (from a policy trained without the floor) that fold the arm through the floor
Q_THROUGH_FLOOR = (0.37, 4.62, 0.76, 4.62, 3.74, -6.13)


def test_floor_stops_the_arm_and_is_not_an_obstacle_contact(env, fns, state0):
    _, step = fns
    s, target = state0, jnp.asarray(Q_THROUGH_FLOOR, jnp.float32)
    zmin, contacts, tip = np.inf, 0.0, env.mj_model.geom("tool_tip").id
    for _ in range(120):
        a = jnp.clip((target - s.pipeline_state.ctrl) / env._action_scale, -1, 1)  # noqa: SLF001
        s = step(s, a)
        zmin = min(zmin, float(s.pipeline_state.geom_xpos[:, tip, 2].min()))
        contacts = max(contacts, float(s.metrics["contacts"].max()))
    # without the floor this pose puts the tool tip 0.23 m under it; the tip's radius is 0.02 m
    assert zmin > 0.0, zmin
    assert contacts == 0.0  # arm-floor contacts are not counted (or penalised) as obstacle hits
    off = jaka.factory(floor_collision=False).mj_model
    assert env.mj_model.geom_conaffinity[env.mj_model.geom("floor").id] == 2
    assert off.geom_conaffinity[off.geom("floor").id] == 0


@pytest.fixture(scope="module")
def cart():
    env = jaka.factory()  # the default control: cartesian
    return env, jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))


def test_cartesian_control_moves_the_tool_as_commanded(cart):
    env, reset, step = cart
    assert env.action_size == 3
    s = reset(jax.random.split(jax.random.PRNGKey(3), B))
    s = _set(s, jnp.arange(B), obstacle=(-1.0, 0.3, C.OBSTACLE_HEIGHT))  # out of the way
    tool = lambda s: np.asarray(s.pipeline_state.site_xpos[:, env._tool_site])  # noqa: E731, SLF001
    # env i: 0 down, 1 +x, 2 -x, 3 hold; 15 steps of 0.01 m commands each (along y the home
    # pose is near the reach limit (+y) or the shoulder singularity (-y))
    cmd = np.array([[0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 0, 0]], np.float32)
    p0 = tool(s)
    for _ in range(15):
        s = step(s, jnp.asarray(cmd))
    for _ in range(10):  # let the servos catch up with the targets
        s = step(s, jnp.zeros((B, 3)))
    moved = tool(s) - p0
    np.testing.assert_allclose(moved[:3], 0.15 * cmd[:3], atol=0.03)  # 0.15 m commanded
    assert np.linalg.norm(moved[3]) < 0.02  # a zero command holds the pose
    axis_z = np.asarray(s.pipeline_state.site_xmat[:, env._tool_site, 2, 2])  # noqa: SLF001
    assert np.all(axis_z < -0.95), axis_z  # the tool still points down


def test_bad_control_rejected():
    with pytest.raises(ValueError, match=r"control must be one of joint, cartesian, got 'ik'"):
        jaka.factory(control="ik")


def test_scripted_expert_presses_and_dodges(cart):
    """The scripted demonstrator (``make_demos expert.algo=scripted``): with the obstacle far
    off or past the button it presses within 180 steps; with it coming (0.5 m ahead) it waits
    at the safe point; never an obstacle contact."""
    env, reset, step = cart
    policy = jax.jit(jaka.scripted_policy(env))
    s = reset(jax.random.split(jax.random.PRNGKey(5), B))
    bx, by = np.asarray(s.info["button_pos"][:, 0]), np.asarray(s.info["button_pos"][:, 1])
    # env 0, 1: at a limit, bouncing back (still >= 0.65 m off after 180 steps for these
    # buttons); 2: 0.5 m ahead, coming; 3: 0.35 m past, moving away
    assert bx[0] < 0 < bx[1]
    ox = np.array([1.0, -1.0, bx[2] + 0.5, bx[3] - 0.35])
    obst = np.stack([ox, by - 0.05, np.full(B, C.OBSTACLE_HEIGHT)], 1)
    s = _set(s, jnp.arange(B), obstacle=obst)
    s = s.replace(info={**s.info, "obstacle_dir": jnp.array([1.0, -1.0, -1.0, -1.0])})
    pressed, contacts = np.zeros(B, bool), np.zeros(B)
    for _ in range(180):
        s = step(s, policy(s.obs))
        pressed |= np.asarray(s.metrics["pressed"]) > 0
        contacts += np.asarray(s.metrics["contacts"])
    assert pressed.tolist() == [True, True, False, True]
    assert contacts.tolist() == [0, 0, 0, 0]
    tool = np.asarray(s.pipeline_state.site_xpos[2, env._tool_site])  # noqa: SLF001
    np.testing.assert_allclose(tool, [0.5 * bx[2], 0.1, 0.75], atol=0.05)  # the safe point
    with pytest.raises(ValueError, match="control='cartesian'"):
        jaka.scripted_policy(jaka.factory(control="joint"))

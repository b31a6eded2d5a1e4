"""JAKA Zu 7 press-the-button task on MJX (after the original PyBullet JAKA environment).

The arm (6 position-servoed hinge joints) must press a button on the floor with its tool tip
while a capsule obstacle slides back and forth along x through the workspace.

* **Action**, ``control="cartesian"`` (default; 3, in [-1, 1]): the tool tip's motion,
  ``action * cartesian_step`` m per step in the world frame (the S-RL Toolbox's robot envs
  default to such end-effector actions). One damped-least-squares IK step turns it into a change
  of the position servos' joint targets (capped at ``action_scale`` per joint, joints at their
  limits left out) while keeping the tool pointing down; servo lag and gravity sag are left to
  the closed loop (the observation has button - tool). On CPU this learnt the press in 1 M steps
  far better than joint actions (BENCHMARKS.md).
  ``control="joint"`` (6, in [-1, 1]): *delta joint targets*, the targets move by
  ``action * action_scale`` (default 0.0628 rad = the Zu 7's 3.14 rad/s joint speed limit times
  the 0.02 s control period). Either way the targets live in ``data.ctrl`` (part of the physics
  state), clipped to the joint ranges, so no extra bookkeeping is needed.
* **Observation** (32; 26 with ``clearance_obs=False``): joint angles (6), joint velocities
  (6), button - tool (3), tool - obstacle (3), target - joint angle (6, the servo lag, which the
  delta scheme makes part of the state), the obstacle's direction of motion (1, +-1), the cap's
  press depth as a fraction of its travel (1) and each arm link's clearance (6, link1..link6).
* **Reward** (original: ``r = 1/(5d) - 0.9 if d < 0.4 else -d``; ``r -= (0.2/d_o)^2``;
  ``r -= 10 * n_contacts``), plus a bonus while the button is pressed::

      reward_dist     = dist_weight * (1/(k max(d, d_min)) - c  if d < t  else  -d)
                        with k = dist_inv_scale, t = dist_threshold, c = 1/(k t) + t (continuous)
      reward_obstacle = -obstacle_weight * (obstacle_scale / max(d_o, obstacle_dist_min))^2
      reward_contact  = -contact_weight * n_contacts
      reward_clear    = -clearance_weight * sum_l clip((m - c_l) / m, 0, 1)^2, m = clearance_margin
      reward_press    = press_bonus * pressed

  d = |tool tip - button top|, d_o = |tool tip - obstacle centre|, n_contacts = arm-obstacle
  contacts with penetration (after the last physics substep), pressed = cap pushed down by at
  least ``press_depth``. c_l = the clearance of arm link l: the smallest surface distance of its
  collision capsules to the obstacle's (negative when they overlap). Each term is in
  ``state.metrics`` (reward_clear as ``reward_clearance``), with ``clearance`` (the smallest
  c_l), ``dist``, ``obstacle_dist``, ``contacts``, ``touching`` (n_contacts > 0) and ``pressed``
  (training logs their per-step means as ``env/<name>``). The clearance term and observation
  are this env's addition to the original, which shaped only the tool tip's distance: contacts
  of the upper arm and forearm, not the tool, dominated (docs/jaka-notes.md).
* **Floor**: arm geoms collide with the floor (``floor_collision``, default on; as in the
  original's PyBullet ground plane). Without it a policy learnt to fold the arm through the floor.
  Floor contacts are neither counted nor penalised as obstacle contacts.
* ``done`` is always 0: the episode length (original 2000 steps) is the training wrapper's job.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from brax.envs.base import Env, State
from mujoco import mjx

from demoppo_jax.envs import registry, rendering
from demoppo_jax.envs.jaka import constants as C
from demoppo_jax.envs.wrappers import CPU_NO_FUSION_XLA_LEVEL

_F32 = jnp.float32


def _f32(x) -> jax.Array:
    return jnp.asarray(x, _F32)


def _contact(data: mjx.Data):
    """The mjx.Contact of ``data`` (moved to ``data._impl`` in recent MJX versions)."""
    impl = getattr(data, "_impl", None)
    return impl.contact if impl is not None and hasattr(impl, "contact") else data.contact


CONTROLS = ("joint", "cartesian")  # action spaces (see the module docstring)
# the config keys that are ``reward_terms``' keyword arguments
REWARD_KEYS = (
    "dist_weight",
    "dist_threshold",
    "dist_inv_scale",
    "dist_min",
    "obstacle_weight",
    "obstacle_scale",
    "obstacle_dist_min",
    "contact_weight",
    "clearance_weight",
    "clearance_margin",
    "press_bonus",
)


def segment_distance(p1: jax.Array, q1: jax.Array, p2: jax.Array, q2: jax.Array) -> jax.Array:
    """Distance between segments p1-q1 and p2-q2 (batched over leading axes; either may be a
    point). Ericson, Real-Time Collision Detection, 5.1.9."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = jnp.sum(d1 * d1, -1), jnp.sum(d2 * d2, -1)
    b, c, f = jnp.sum(d1 * d2, -1), jnp.sum(d1 * r, -1), jnp.sum(d2 * r, -1)
    tiny = 1e-12
    safe_a, safe_e = jnp.maximum(a, tiny), jnp.maximum(e, tiny)
    denom = a * e - b * b  # >= 0; 0 for parallel segments (then any s: take 0)
    s = jnp.where(denom > tiny, jnp.clip((b * f - c * e) / jnp.maximum(denom, tiny), 0, 1), 0.0)
    s = jnp.where(e > tiny, s, jnp.clip(-c / safe_a, 0.0, 1.0))  # p2-q2 a point: t = 0
    s = jnp.where(a > tiny, s, 0.0)
    t = jnp.where(e > tiny, (b * s + f) / safe_e, 0.0)
    # t outside [0, 1]: clamp it and recompute s for it
    t_c = jnp.clip(t, 0.0, 1.0)
    s = jnp.where((t != t_c) & (a > tiny), jnp.clip((t_c * b - c) / safe_a, 0.0, 1.0), s)
    diff = (p1 + s[..., None] * d1) - (p2 + t_c[..., None] * d2)
    return jnp.linalg.norm(diff, axis=-1)


def reward_terms(
    dist: jax.Array,
    obstacle_dist: jax.Array,
    n_contacts: jax.Array,
    pressed: jax.Array,
    clearances: jax.Array,
    *,
    dist_weight: float,
    dist_threshold: float,
    dist_inv_scale: float,
    dist_min: float,
    obstacle_weight: float,
    obstacle_scale: float,
    obstacle_dist_min: float,
    contact_weight: float,
    clearance_weight: float,
    clearance_margin: float,
    press_bonus: float,
) -> dict[str, jax.Array]:
    """The reward terms (float32 scalars); their sum is the reward. See the module docstring."""
    offset = 1.0 / (dist_inv_scale * dist_threshold) + dist_threshold
    near = 1.0 / (dist_inv_scale * jnp.maximum(dist, dist_min)) - offset
    r_dist = dist_weight * jnp.where(dist < dist_threshold, near, -dist)
    r_obst = (
        -obstacle_weight * (obstacle_scale / jnp.maximum(obstacle_dist, obstacle_dist_min)) ** 2
    )
    near_obstacle = jnp.clip((clearance_margin - clearances) / clearance_margin, 0.0, 1.0)
    return {
        "reward_dist": _f32(r_dist),
        "reward_obstacle": _f32(r_obst),
        "reward_contact": _f32(-contact_weight * n_contacts),
        "reward_clearance": _f32(-clearance_weight * jnp.sum(near_obstacle**2, -1)),
        "reward_press": _f32(press_bonus * pressed),
    }


class JakaPressButton(Env):
    """Press the button with the JAKA Zu 7, never touching the moving obstacle (MJX backend)."""

    # XLA's CPU fusion emitters make MJX's kinematics along this arm's 7-body chain cost
    # exponentially more with depth: without them a physics step of 16 envs takes 0.32 ms, not
    # 13.3 ms (docs/perf-notes.md). XLA's optimisation level: at level 1 (``CPU_STEP_OPTIONS``)
    # its epoch is slower (bench/cpu_options.py); None leaves the level to XLA.
    CPU_COMPILER_OPTIONS = CPU_NO_FUSION_XLA_LEVEL

    def __init__(self, *, xml_path: str | None = None, **overrides: Any):
        """``overrides``: keys of ``default_config()`` (where each default and its meaning are),
        ``episode_length`` excepted (``envs.make`` hands it to the wrappers)."""
        cfg = registry.constructor_config("jaka", default_config, overrides)
        self.mj_model = mujoco.MjModel.from_xml_path(str(xml_path or C.SCENE_XML))
        m = self.mj_model
        if cfg["floor_collision"]:  # arm-floor pairs (arm geoms have contype 2)
            m.geom_conaffinity[m.geom("floor").id] = 2
        self.sys = mjx.put_model(m)
        self._n_substeps = int(cfg["n_substeps"])
        self._action_scale = float(cfg["action_scale"])
        control = cfg["control"]
        if control not in CONTROLS:
            raise ValueError(f"control must be one of {', '.join(CONTROLS)}, got {control!r}")
        self._control = control
        self._cart_step = float(cfg["cartesian_step"])
        self._ik_damping = float(cfg["ik_damping"])
        self._orient_gain = float(cfg["orientation_gain"])
        self._init_qpos = np.asarray(cfg["init_qpos"], np.float32)
        self._init_noise = float(cfg["init_noise"])
        self._button_x = tuple(map(float, cfg["button_x_range"]))
        self._button_y = tuple(map(float, cfg["button_y_range"]))
        self._obst_dx = tuple(map(float, cfg["obstacle_offset_x_range"]))
        self._obst_dy = tuple(map(float, cfg["obstacle_offset_y_range"]))
        self._obst_speed = float(cfg["obstacle_speed"])
        self._obst_xlim = tuple(map(float, cfg["obstacle_x_limits"]))
        self._press_depth = float(cfg["press_depth"])
        self._clearance_obs = bool(cfg["clearance_obs"])
        if not cfg["clearance_margin"] > 0:
            raise ValueError(f"clearance_margin must be > 0 (m), got {cfg['clearance_margin']!r}")
        self._reward_kw = {k: cfg[k] for k in REWARD_KEYS}
        if self._init_qpos.shape != (6,):
            raise ValueError(f"init_qpos must have 6 entries, got {self._init_qpos.shape}")

        jid = [m.joint(n).id for n in C.JOINTS]
        self._arm_qadr = np.array([m.jnt_qposadr[j] for j in jid])
        self._arm_vadr = np.array([m.jnt_dofadr[j] for j in jid])
        self._button_qadr = int(m.jnt_qposadr[m.joint(C.BUTTON_JOINT).id])
        self._ctrl_lo = np.asarray(m.actuator_ctrlrange[:, 0], np.float32)
        self._ctrl_hi = np.asarray(m.actuator_ctrlrange[:, 1], np.float32)
        self._tool_site = m.site(C.TOOL_SITE).id
        self._tool_body = int(m.site_bodyid[self._tool_site])
        self._button_site = m.site(C.BUTTON_SITE).id
        self._button_body = m.body(C.BUTTON_BODY).id
        self._obst_mocap = int(m.body_mocapid[m.body(C.OBSTACLE_BODY).id])
        self._obst_body = m.body(C.OBSTACLE_BODY).id
        self._obst_geom = m.geom(C.OBSTACLE_GEOM).id
        self._obst_z = float(m.body_pos[self._obst_body][2])
        # collision capsules (a sphere: half-length 0) of the arm and the obstacle; link of each
        geoms = [m.geom(g).id for g in C.ARM_GEOMS]
        capsule = {int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_SPHERE)}
        if any(int(m.geom_type[g]) not in capsule for g in [*geoms, self._obst_geom]):
            raise ValueError("the JAKA clearance needs capsule or sphere collision geoms")
        self._arm_geoms = np.array(geoms)
        half = np.where(m.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE, m.geom_size[:, 1], 0.0)
        self._geom_half = np.asarray(half, np.float32)
        self._geom_radius = np.asarray(m.geom_size[:, 0], np.float32)
        links = [m.body(b).name for b in m.geom_bodyid[self._arm_geoms]]
        self._link_of_geom = np.array([C.ARM_LINKS.index(n) for n in links])

    # ------------------------------------------------------------------ API
    @property
    def dt(self) -> float:
        return float(self.mj_model.opt.timestep) * self._n_substeps

    @property
    def observation_size(self) -> int:
        return 26 + (len(C.ARM_LINKS) if self._clearance_obs else 0)

    @property
    def action_size(self) -> int:
        return 3 if self._control == "cartesian" else 6

    @property
    def backend(self) -> str:
        return "mjx"

    def reset(self, rng: jax.Array) -> State:
        k_q, k_bx, k_by, k_side, k_ox, k_oy, k_dir = jax.random.split(rng, 7)
        noise = jax.random.uniform(k_q, (6,), minval=-self._init_noise, maxval=self._init_noise)
        q_arm = jnp.clip(self._init_qpos + noise, self._ctrl_lo, self._ctrl_hi)
        bx = jax.random.uniform(k_bx, (), minval=self._button_x[0], maxval=self._button_x[1])
        by = jax.random.uniform(k_by, (), minval=self._button_y[0], maxval=self._button_y[1])
        side = jnp.where(jax.random.bernoulli(k_side), 1.0, -1.0)
        dx = jax.random.uniform(k_ox, (), minval=self._obst_dx[0], maxval=self._obst_dx[1])
        dy = jax.random.uniform(k_oy, (), minval=self._obst_dy[0], maxval=self._obst_dy[1])
        ox = jnp.clip(bx + side * dx, *self._obst_xlim)
        direction = _f32(jnp.where(jax.random.bernoulli(k_dir), 1.0, -1.0))

        button_pos = _f32(jnp.stack([bx, by, 0.0]))

        data = mjx.make_data(self.sys)
        qpos = data.qpos.at[self._arm_qadr].set(q_arm)
        mocap_pos = data.mocap_pos.at[self._obst_mocap].set(jnp.stack([ox, by + dy, self._obst_z]))
        data = data.replace(qpos=_f32(qpos), ctrl=_f32(q_arm), mocap_pos=_f32(mocap_pos))
        data = mjx.forward(self.model_with_button(button_pos), data)
        obs, metrics, reward = self._observe(data, direction)
        info = {"obstacle_dir": direction, "button_pos": button_pos}
        return State(data, obs, reward, jnp.zeros((), _F32), metrics, info)

    def step(self, state: State, action: jax.Array) -> State:
        data = state.pipeline_state
        action = jnp.clip(_f32(action), -1.0, 1.0)
        if self._control == "cartesian":
            dq = self._ik_delta(data, action * self._cart_step)
        else:
            dq = action * self._action_scale
        ctrl = jnp.clip(data.ctrl + dq, self._ctrl_lo, self._ctrl_hi)

        # obstacle: slide along x, bounce at the limits
        direction = state.info["obstacle_dir"]
        pos = data.mocap_pos[self._obst_mocap]
        x = pos[0] + direction * self._obst_speed
        lo, hi = self._obst_xlim
        direction = _f32(jnp.where(x >= hi, -1.0, jnp.where(x <= lo, 1.0, direction)))
        pos = pos.at[0].set(jnp.clip(x, lo, hi))
        data = data.replace(ctrl=_f32(ctrl), mocap_pos=data.mocap_pos.at[self._obst_mocap].set(pos))

        sys = self.model_with_button(state.info["button_pos"])

        def substep(d, _):
            return mjx.step(sys, d), None

        data = jax.lax.scan(substep, data, (), self._n_substeps)[0]
        obs, metrics, reward = self._observe(data, direction)
        return state.replace(
            pipeline_state=data,
            obs=obs,
            reward=reward,
            done=jnp.zeros((), _F32),
            metrics=metrics,
            info={**state.info, "obstacle_dir": direction},
        )

    # ------------------------------------------------------------ internals
    def _ik_delta(self, data: mjx.Data, dx: jax.Array) -> jax.Array:
        """Joint-target change that moves the tool tip by ``dx`` (world, m) and tilts the tool
        towards pointing straight down: damped least squares on the site Jacobian, the tilt rows
        weighted by ``orientation_gain`` (rotation about the tool axis is held), joints that
        would pass their limits left out of a second solve, each change capped at
        ``action_scale``."""
        tool = data.site_xpos[self._tool_site]
        jacp, jacr = mjx.jac(self.sys, data, tool, self._tool_body)  # (nv, 3) each
        w = self._orient_gain
        jac = jnp.concatenate([jacp[self._arm_vadr].T, w * jacr[self._arm_vadr].T])  # (6, 6)
        axis = data.site_xmat[self._tool_site][:, 2]  # the tool's pointing direction
        err = jnp.concatenate([dx, w * jnp.cross(axis, jnp.array([0.0, 0.0, -1.0], _F32))])
        eye = self._ik_damping**2 * jnp.eye(6, dtype=_F32)

        def solve(j):
            return j.T @ jnp.linalg.solve(j @ j.T + eye, err)

        dq = solve(jac)
        target = data.ctrl + dq
        blocked = ((target > self._ctrl_hi) & (dq > 0)) | ((target < self._ctrl_lo) & (dq < 0))
        dq = solve(jnp.where(blocked[None, :], 0.0, jac))
        return jnp.clip(dq, -self._action_scale, self._action_scale)

    def model_with_button(self, button_pos: jax.Array) -> mjx.Model:
        """The MJX model with the button (a static body: its cap is a jointed child, which MJX
        would not carry along with a mocap body) at ``button_pos``; per env under vmap."""
        return self.sys.replace(body_pos=self.sys.body_pos.at[self._button_body].set(button_pos))

    def mj_model_for(self, state: State) -> mujoco.MjModel:
        """A MuJoCo (C) model copy with this episode's button placed, for rendering."""
        m = copy.copy(self.mj_model)
        m.body_pos[self._button_body] = np.asarray(state.info["button_pos"])
        return m

    def n_obstacle_contacts(self, data: mjx.Data) -> jax.Array:
        """Arm-obstacle contacts with penetration (the obstacle only pairs with arm geoms)."""
        con = _contact(data)
        if con.dist.shape[0] == 0:
            return jnp.zeros((), _F32)
        geom = con.geom
        hit = (geom[:, 0] == self._obst_geom) | (geom[:, 1] == self._obst_geom)
        return jnp.sum(hit & (con.dist < 0.0)).astype(_F32)

    def link_clearances(self, data: mjx.Data) -> jax.Array:
        """[6] each arm link's (``C.ARM_LINKS``) clearance to the obstacle (m): the smallest
        surface distance of its collision capsules to the obstacle's, negative when overlapping."""

        def segment(g):
            axis = data.geom_xmat[g][..., :, 2] * self._geom_half[g][..., None]
            return data.geom_xpos[g] - axis, data.geom_xpos[g] + axis

        p1, q1 = segment(self._arm_geoms)
        p2, q2 = segment(self._obst_geom)
        dist = segment_distance(p1, q1, p2[None], q2[None])
        gap = dist - self._geom_radius[self._arm_geoms] - self._geom_radius[self._obst_geom]
        per_link = jnp.full((len(C.ARM_LINKS),), jnp.inf, _F32)
        return per_link.at[self._link_of_geom].min(_f32(gap))

    def _observe(self, data: mjx.Data, direction: jax.Array):
        tool = data.site_xpos[self._tool_site]
        button = data.site_xpos[self._button_site]
        obstacle = data.xpos[self._obst_body]
        q = data.qpos[self._arm_qadr]
        depth = jnp.clip(-data.qpos[self._button_qadr], 0.0, None)
        dist = jnp.linalg.norm(button - tool)
        obst_dist = jnp.linalg.norm(tool - obstacle)
        n_contacts = self.n_obstacle_contacts(data)
        pressed = _f32(depth >= self._press_depth)
        clear = self.link_clearances(data)
        terms = reward_terms(dist, obst_dist, n_contacts, pressed, clear, **self._reward_kw)
        reward = _f32(sum(terms.values()))
        metrics = {
            **terms,
            "dist": _f32(dist),
            "obstacle_dist": _f32(obst_dist),
            "contacts": n_contacts,
            "touching": _f32(n_contacts > 0),  # its mean over steps: the share of steps touching
            "pressed": pressed,
            "clearance": jnp.min(clear),
        }
        obs = jnp.concatenate(
            [
                q,
                data.qvel[self._arm_vadr],
                button - tool,
                tool - obstacle,
                data.ctrl - q,
                direction[None],
                (depth / C.BUTTON_TRAVEL)[None],
                *([clear] if self._clearance_obs else []),
            ]
        )
        return _f32(obs), metrics, reward

    # ------------------------------------------------------------ rendering
    def render(
        self,
        trajectory: State | mjx.Data | Sequence[mjx.Data],
        height: int = 480,
        width: int = 640,
        camera: str = "overview",
    ) -> list[np.ndarray]:
        """RGB frames of unbatched pipeline states (needs an OpenGL backend, e.g. MUJOCO_GL=egl)."""
        if isinstance(trajectory, State):
            trajectory = [trajectory.pipeline_state]
        elif isinstance(trajectory, mjx.Data):
            trajectory = [trajectory]
        model = copy.deepcopy(self.mj_model)
        data = mujoco.MjData(model)

        def datas():
            for d in trajectory:
                model.body_pos[self._button_body] = np.asarray(d.xpos[self._button_body])
                yield rendering.from_mjx(model, d, data)

        return rendering.render(model, datas(), height, width, camera)


def default_config() -> dict[str, Any]:
    """A fresh config of ``jaka``: the one place each default lives (every key but
    ``episode_length`` is a keyword of ``JakaPressButton``, which starts from these values)."""
    return {
        "episode_length": 2000,  # env steps per episode (original: 2000; the wrapper applies it)
        "n_substeps": 4,  # 0.005 s physics steps per env step -> 0.02 s control period
        "action_scale": 0.0628,  # max joint-target change per step (rad): 3.14 rad/s * 0.02 s
        "init_qpos": list(C.HOME_QPOS),  # initial joint angles (rad): tool 0.7 m up, facing down
        "init_noise": 0.05,  # U(-a, a) noise (rad) added to each initial joint angle
        "button_x_range": [-0.2, 0.2],  # button x ~ U(lo, hi) (m, world)
        "button_y_range": [0.4, 0.5],  # button y ~ U(lo, hi) (m, world)
        "obstacle_offset_x_range": [0.3, 0.4],  # obstacle x = button x +- U(lo, hi), random side
        "obstacle_offset_y_range": [-0.1, 0.0],  # obstacle y = button y + U(lo, hi)
        "obstacle_speed": 0.002,  # obstacle x change per env step (m), as in the original
        "obstacle_x_limits": [-1.0, 1.0],  # the obstacle bounces between these x (m)
        "press_depth": 0.005,  # cap depression (m, travel 0.01) that counts as pressed
        "dist_weight": 1.0,  # weight of the distance-shaping term
        "dist_threshold": 0.4,  # t: below it 1/(k d) - c, above it -d (original 0.4)
        "dist_inv_scale": 5.0,  # k in 1/(k d) (original 5)
        "dist_min": 0.02,  # d is clipped from below at this (m) in 1/(k d)
        "obstacle_weight": 1.0,  # weight of the -(scale/d_o)^2 obstacle-distance penalty
        "obstacle_scale": 0.2,  # scale in -(scale/d_o)^2 (original 0.2 m)
        "obstacle_dist_min": 0.05,  # d_o is clipped from below at this (m)
        # penalty per arm-obstacle contact (original 10; continuous 40). The shipped fine-tune
        # (demos/jaka/ppo_2000steps_ft) ran at 100 with clearance_weight 40: touched in 1-2 %
        "contact_weight": 10.0,
        # each arm link within clearance_margin of the obstacle costs up to clearance_weight per
        # step (not in the original, whose shaping saw only the tool: the shipped policy's
        # contacts are the upper arm's and forearm's, 81 % of them after the press;
        # docs/jaka-notes.md); 0 = the original reward
        "clearance_weight": 10.0,
        "clearance_margin": 0.1,  # m
        "clearance_obs": True,  # the 6 link clearances in the observation (False: the original 26)
        "press_bonus": 10.0,  # bonus per step while the button is pressed
        "floor_collision": True,  # arm-floor contacts (off: the arm passes through the floor)
        "control": "cartesian",  # cartesian: tool motion (3, IK) | joint: delta joint targets (6)
        "cartesian_step": 0.01,  # cartesian: tool displacement (m) per step at |action| = 1
        "ik_damping": 0.05,  # cartesian: damping of the least-squares IK step
        "orientation_gain": 0.3,  # cartesian: weight (m/rad) of keeping the tool pointing down
    }


def factory(**cfg: Any) -> JakaPressButton:
    return JakaPressButton(**cfg)

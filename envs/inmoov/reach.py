"""InMoov reach task on MJX: touch the tomato with the right index fingertip.

The paper's InMoov task (a PyBullet env of the authors' S-RL Toolbox fork) ported to MuJoCo MJX:

* **Robot**: upper body on a pedestal, 53 hinge joints driven by 53 position servos
  (``xmls/inmoov.xml``). Actions in ``[-1, 1]^53`` are mapped linearly onto each servo's
  ``ctrlrange`` (= its joint range): the action is a joint *position target*.
* **Target**: the tomato, a mocap sphere (r = 0.035 m) at the original position
  ``(0.20, 0.35, 1.45)`` plus a uniform offset in ``[-target_range, target_range]`` per axis,
  drawn at every reset (reachable for offsets up to about 0.1 m; the default is 0.05 m).
* **Observation** (109): joint angles (53), joint velocities (53), fingertip - tomato (3).
* **Reward**: ``-distance_weight * d + bonus_weight * [d < bonus_radius]
  + contact_weight * n_contacts``, d = |fingertip - tomato centre|. The original reward was
  ``-d`` (0 inside 0.1 m) plus the number of finger-tomato contacts; the default bonus of 0.1
  reproduces the original's +0.1 step at the 0.1 m radius. Each term is logged in
  ``state.metrics`` (zero at reset, same keys at reset and step).
* **Episode**: no termination (``done`` is always 0); the 1000-step limit of the original is
  ``episode_length`` in the registry config, applied by the training wrapper.

``pipeline_state`` is a raw ``mujoco.mjx.Data``: ``pipeline_state.mocap_pos[0]`` is the tomato
and ``pipeline_state.site_xpos[env.tip_site_id]`` the fingertip. After ``reset`` only the
kinematics (positions, orientations) are computed; ``step`` runs the full ``mjx.step``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from brax.envs.base import Env, State
from mujoco import mjx

from demoppo_jax.envs import registry, rendering
from demoppo_jax.envs.inmoov import constants as C
from demoppo_jax.envs.wrappers import CPU_NO_FUSION_XLA_LEVEL

_F32 = jnp.float32


def default_config() -> dict[str, Any]:
    """A fresh default config of the ``inmoov`` env (every tunable, one comment each): the one
    place each default lives (``InMoovReach`` starts from these values)."""
    return {
        "episode_length": 1000,  # steps per episode before truncation (original: 1000)
        "n_frames": 4,  # physics steps per env step: control dt = n_frames * timestep = 0.02 s
        "timestep": 0.005,  # physics timestep in seconds (MuJoCo Euler, eulerdamp disabled)
        "distance_weight": 1.0,  # weight of the -|fingertip - tomato| term
        "bonus_weight": 0.1,  # reward added while the fingertip is within bonus_radius
        "bonus_radius": 0.1,  # metres; the original zeroed its -d penalty inside 0.1 m
        "contact_weight": 1.0,  # reward per fingertip-tomato contact (original: +1 per contact)
        "tomato_contact": True,  # simulate the fingertip-tomato contact pair (False: no contacts)
        "target_range": [0.05, 0.05, 0.05],  # half-width (m) of the uniform tomato offset per axis
        "reset_noise_scale": 0.0,  # uniform noise (rad) on the initial joint angles (original: 0)
    }


class InMoovReach(Env):
    """Single, unbatched InMoov reach env on MJX (jit/vmap-able ``reset`` and ``step``)."""

    CPU_COMPILER_OPTIONS = CPU_NO_FUSION_XLA_LEVEL  # its epoch at level 1 is slower

    def __init__(self, *, xml_path: str = C.SCENE_XML, **overrides: Any):
        """``overrides``: keys of ``default_config()`` (where each default and its meaning are),
        ``episode_length`` excepted (``envs.make`` hands it to the wrappers)."""
        cfg = registry.constructor_config("inmoov", default_config, overrides)
        n_frames = cfg["n_frames"]
        if n_frames < 1:
            raise ValueError(f"n_frames must be >= 1, got {n_frames}")
        mj_model = mujoco.MjModel.from_xml_path(os.fspath(xml_path))
        mj_model.opt.timestep = float(cfg["timestep"])
        if not cfg["tomato_contact"]:
            mj_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self._mj_model = mj_model
        self._mjx_model = mjx.put_model(mj_model)
        self._n_frames = int(n_frames)
        self._distance_weight = float(cfg["distance_weight"])
        self._bonus_weight = float(cfg["bonus_weight"])
        self._bonus_radius = float(cfg["bonus_radius"])
        self._contact_weight = float(cfg["contact_weight"])
        self._tomato_contact = bool(cfg["tomato_contact"])
        target_range = np.asarray(cfg["target_range"], np.float32)
        self._target_range = np.broadcast_to(target_range, (3,)).copy()
        self._reset_noise_scale = float(cfg["reset_noise_scale"])

        self.tip_site_id = mj_model.site(C.TIP_SITE).id
        self._tomato_mocap_id = int(mj_model.body_mocapid[mj_model.body(C.TOMATO_BODY).id])
        self._tomato_home = np.asarray(C.TOMATO_POS, np.float32)
        lo, hi = mj_model.actuator_ctrlrange.T.astype(np.float32)
        self._ctrl_lo, self._ctrl_hi = lo, hi
        self._jnt_lo, self._jnt_hi = mj_model.jnt_range.T.astype(np.float32)
        self._init_qpos = mj_model.qpos0.astype(np.float32)
        # servo targets that hold the initial pose (all joint ranges contain 0)
        self._init_ctrl = np.clip(self._init_qpos[mj_model.actuator_trnid[:, 0]], lo, hi)

    # -- Env API ---------------------------------------------------------------------------

    def reset(self, rng: jax.Array) -> State:
        k_target, k_qpos = jax.random.split(rng)
        offset = jax.random.uniform(k_target, (3,), _F32, -1.0, 1.0) * self._target_range
        target = jnp.asarray(self._tomato_home + offset, _F32)
        qpos = jnp.asarray(self._init_qpos, _F32)
        if self._reset_noise_scale > 0:
            noise = jax.random.uniform(k_qpos, qpos.shape, _F32, -1.0, 1.0)
            qpos = jnp.clip(qpos + self._reset_noise_scale * noise, self._jnt_lo, self._jnt_hi)
        data = mjx.make_data(self._mjx_model)
        mocap_pos = data.mocap_pos.at[self._tomato_mocap_id].set(target)
        data = data.replace(
            qpos=qpos,
            qvel=jnp.zeros_like(data.qvel),
            ctrl=jnp.asarray(self._init_ctrl, _F32),
            mocap_pos=mocap_pos,
        )
        # positions only (site_xpos for the observation): mjx.step recomputes everything else,
        # and a full mjx.forward here would double the compile time of reset
        data = mjx.kinematics(self._mjx_model, data)
        obs = self._get_obs(data)
        zero = jnp.zeros((), _F32)
        terms = self._reward_terms(data)
        metrics = {k: zero for k in terms if k.startswith("reward_")}
        metrics.update(distance=terms["distance"], contact=terms["contact"])
        return State(data, obs, zero, zero, metrics, {})

    def step(self, state: State, action: jax.Array) -> State:
        action = jnp.clip(jnp.asarray(action, _F32), -1.0, 1.0)
        ctrl = self._ctrl_lo + 0.5 * (action + 1.0) * (self._ctrl_hi - self._ctrl_lo)
        data = state.pipeline_state.replace(ctrl=ctrl)

        def physics_step(d, _):
            return mjx.step(self._mjx_model, d), None

        data, _ = jax.lax.scan(physics_step, data, None, length=self._n_frames)
        terms = self._reward_terms(data)
        reward = terms["reward_distance"] + terms["reward_bonus"] + terms["reward_contact"]
        return state.replace(
            pipeline_state=data,
            obs=self._get_obs(data),
            reward=jnp.asarray(reward, _F32),
            done=jnp.zeros((), _F32),
            metrics=terms,
        )

    @property
    def observation_size(self) -> int:
        return 2 * self._mj_model.nq + 3

    @property
    def action_size(self) -> int:
        return self._mj_model.nu

    @property
    def backend(self) -> str:
        return "mjx"

    # -- helpers ---------------------------------------------------------------------------

    @property
    def mj_model(self) -> mujoco.MjModel:
        """The MuJoCo model (CPU), e.g. for ``mujoco.Renderer`` or the viewer."""
        return self._mj_model

    @property
    def mjx_model(self) -> mjx.Model:
        return self._mjx_model

    @property
    def dt(self) -> float:
        """Control timestep in seconds."""
        return float(self._mj_model.opt.timestep) * self._n_frames

    def tip_and_target(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        """World positions of the right index fingertip and of the tomato centre."""
        return data.site_xpos[self.tip_site_id], data.mocap_pos[self._tomato_mocap_id]

    def _get_obs(self, data: mjx.Data) -> jax.Array:
        tip, target = self.tip_and_target(data)
        return jnp.concatenate([data.qpos, data.qvel, tip - target]).astype(_F32)

    def _num_contacts(self, data: mjx.Data) -> jax.Array:
        if not self._tomato_contact:
            return jnp.zeros((), _F32)
        contact = getattr(data, "_impl", data).contact  # the only pair: fingertip-tomato
        if contact.dist.shape[0] == 0:
            return jnp.zeros((), _F32)
        return jnp.sum(contact.dist < 0.0).astype(_F32)

    def _reward_terms(self, data: mjx.Data) -> dict[str, jax.Array]:
        tip, target = self.tip_and_target(data)
        dist = jnp.linalg.norm(tip - target)
        n_contacts = self._num_contacts(data)
        terms = {
            "reward_distance": -self._distance_weight * dist,
            "reward_bonus": self._bonus_weight * (dist < self._bonus_radius),
            "reward_contact": self._contact_weight * n_contacts,
            "distance": dist,
            "contact": n_contacts,
        }
        return {k: jnp.asarray(v, _F32) for k, v in terms.items()}


def render(
    mj_model: mujoco.MjModel,
    qpos: np.ndarray | None = None,
    target: Sequence[float] | None = None,
    camera: str = "front_right",
    width: int = 800,
    height: int = 600,
) -> np.ndarray:
    """Renders one frame (H, W, 3 uint8) with the offscreen MuJoCo renderer.

    Needs an OpenGL backend: set ``MUJOCO_GL=egl`` (or ``osmesa``) on a headless machine.
    """
    data = rendering.posed(mj_model, qpos, None if target is None else {C.TOMATO_BODY: target})
    return rendering.render(mj_model, [data], height, width, camera)[0]


def picture_pose(mj_model: mujoco.MjModel) -> np.ndarray:
    """The pose of docs/images/inmoov.png: REACH_POSE with the right hand pointing its index."""
    pose = dict(C.REACH_POSE)
    curl = ("middle1", "middle", "middle3", "ring", "ring3", "ring4", "pinky", "pinky3", "pinky4")
    pose.update({f"right_{j}": -1.3 for j in curl})
    pose.update({"right_thumb1": -0.9, "right_thumb": 0.6, "head_leftright": 0.3})
    pose.update({"left_shoulder_side": -1.1, "left_bicep": -0.3})
    qpos = mj_model.qpos0.copy()
    for name, value in pose.items():
        j = mj_model.joint(name).id
        qpos[mj_model.jnt_qposadr[j]] = np.clip(value, *mj_model.jnt_range[j])
    return qpos


def main(argv: Sequence[str] | None = None) -> None:
    """``MUJOCO_GL=egl python -m envs.inmoov.reach [out.png]``: renders the docs picture.

    MUJOCO_GL must be set before ``mujoco`` is imported (egl or osmesa on a headless machine).
    """
    import sys

    import PIL.Image

    argv = sys.argv[1:] if argv is None else argv
    out = argv[0] if argv else "docs/images/inmoov.png"
    mj_model = mujoco.MjModel.from_xml_path(C.SCENE_XML)
    img = render(mj_model, picture_pose(mj_model), C.TOMATO_POS)
    os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    PIL.Image.fromarray(img).save(out)
    print(f"wrote {out} ({img.shape[1]}x{img.shape[0]})")


if __name__ == "__main__":
    main()

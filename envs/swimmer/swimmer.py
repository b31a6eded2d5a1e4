"""Gym/Brax 3-link Swimmer on the MJX backend.

Brax ships a Swimmer (``brax.envs.swimmer``) but only for its ``generalized`` pipeline; it
refuses ``backend='mjx'``. MJX implements the inertia-box fluid model the swimmer moves with
(``option density/viscosity``; ``mujoco.mjx._src.passive._fluid``) for the Euler and RK4
integrators, but refuses it with ``implicitfast`` (``mjx.put_model`` raises
"implicitfast not implemented for fluid drag"). ``xmls/swimmer.xml`` is Brax's swimmer.xml
(semi-implicit Euler, dt 0.01, gear 150, density 4000, viscosity 0.1, no collisions), so this
env is Brax's Swimmer with the physics of MuJoCo C / MJX.

Reward, observation and reset follow Brax/Gym's Swimmer:

* reward = ``forward_reward_weight * x_velocity - ctrl_cost_weight * sum(action**2)``, with
  ``x_velocity`` the finite-difference velocity of the torso's ``slider1`` position
  (``qpos[0]``, the torso frame, as in Gym and Brax) over one env step ``dt = 0.01 * n_frames``.
* observation = ``qpos[2:]`` (torso heading, two joint angles) and ``qvel`` (5): 8 dims; with
  ``exclude_current_positions_from_observation=False`` also the torso x, y (10 dims).
* reset: ``qpos0 + U(-s, s)`` and ``U(-s, s)`` velocities, ``s = reset_noise_scale``.
* ``done`` is always 0: the swimmer never terminates (the time limit lives in the wrappers).

Actions are in ``[-1, 1]^2`` (the actuators' ctrlrange; MuJoCo clamps ``ctrl`` to it, the
control cost uses the action as given, as in Brax).

Agreement with the references is checked in ``tests/test_swimmer.py`` (numbers there).
"""

from __future__ import annotations

import pathlib
import warnings
from typing import Any

import jax
import jax.numpy as jnp
import mujoco
from brax import base
from brax.envs.base import PipelineEnv, State
from brax.io import mjcf

from demoppo_jax.envs import registry
from demoppo_jax.envs.solver import apply_solver_budget, pop_solver_budget

XML_PATH = pathlib.Path(__file__).resolve().parent / "xmls" / "swimmer.xml"

# Same keys in reset and step (the training loop averages them per episode).
METRIC_KEYS = (
    "reward_fwd",
    "reward_ctrl",
    "x_position",
    "y_position",
    "distance_from_origin",
    "x_velocity",
    "y_velocity",
)


def default_config() -> dict[str, Any]:
    """A fresh dict: ``episode_length`` plus every ``Swimmer`` override, the one place each
    default lives (``Swimmer`` starts from these values)."""
    return {
        "episode_length": 1000,  # steps before truncation (Gym's Swimmer time limit)
        "forward_reward_weight": 1.0,  # weight of the torso's x velocity (Gym/Brax: 1.0)
        "ctrl_cost_weight": 1e-4,  # weight of the sum(action**2) penalty (Gym/Brax: 1e-4)
        "reset_noise_scale": 0.1,  # qpos/qvel reset noise U(-s, s) (Gym/Brax: 0.1)
        "exclude_current_positions_from_observation": True,  # drop torso x, y: 8-dim obs
        "n_frames": 4,  # physics steps (dt 0.01) per env step: env dt 0.04 as in Gym/Brax
        # MJX solver budget per physics step; null = the XML's (8 iterations, 50 line-search
        # steps). 2 and 8 step a random-action rollout bit-identically, at a bounded cost
        # under vmap (tests/test_swimmer.py)
        "solver_iterations": None,
        "ls_iterations": None,
    }


def load_mj_model() -> mujoco.MjModel:
    """The swimmer's ``mujoco.MjModel`` (also the MuJoCo C reference in the tests)."""
    return mujoco.MjModel.from_xml_path(str(XML_PATH))


class Swimmer(PipelineEnv):
    """Gym/Brax Swimmer (3 links, 2 rotors, viscous fluid) stepped by MJX."""

    def __init__(self, **overrides: Any):
        """``overrides``: keys of ``default_config()`` (where each default and its meaning are),
        ``episode_length`` excepted (``envs.make`` hands it to the wrappers)."""
        cfg = registry.constructor_config("swimmer", default_config, overrides)
        budget = pop_solver_budget("swimmer", cfg)
        with warnings.catch_warnings():
            # mjcf.load_model warns that Brax's own pipelines are unmaintained; we use MJX.
            warnings.filterwarnings("ignore", message="Brax System", category=UserWarning)
            sys = apply_solver_budget(mjcf.load_model(load_mj_model()), budget)
        super().__init__(sys=sys, backend="mjx", n_frames=cfg["n_frames"])
        self._forward_reward_weight = cfg["forward_reward_weight"]
        self._ctrl_cost_weight = cfg["ctrl_cost_weight"]
        self._reset_noise_scale = cfg["reset_noise_scale"]
        self._exclude_current_positions_from_observation = cfg[
            "exclude_current_positions_from_observation"
        ]

    def reset(self, rng: jax.Array) -> State:
        _, rng_q, rng_qd = jax.random.split(rng, 3)
        s = self._reset_noise_scale
        qpos = self.sys.init_q + jax.random.uniform(
            rng_q, (self.sys.q_size(),), minval=-s, maxval=s
        )
        qvel = jax.random.uniform(rng_qd, (self.sys.qd_size(),), minval=-s, maxval=s)
        pipeline_state = self.pipeline_init(qpos, qvel)
        zero = jnp.zeros(())
        metrics = self._metrics(pipeline_state.q[:2], zero, zero, zero, zero)
        return State(pipeline_state, self._get_obs(pipeline_state), zero, zero, metrics)

    def step(self, state: State, action: jax.Array) -> State:
        pipeline_state0 = state.pipeline_state
        pipeline_state = self.pipeline_step(pipeline_state0, action)

        xy = pipeline_state.q[:2]
        xy_velocity = (xy - pipeline_state0.q[:2]) / self.dt
        forward_reward = self._forward_reward_weight * xy_velocity[0]
        ctrl_cost = self._ctrl_cost_weight * jnp.sum(jnp.square(action))
        reward = forward_reward - ctrl_cost

        metrics = self._metrics(xy, forward_reward, -ctrl_cost, xy_velocity[0], xy_velocity[1])
        return state.replace(
            pipeline_state=pipeline_state,
            obs=self._get_obs(pipeline_state),
            reward=reward,
            done=jnp.zeros(()),
            metrics=metrics,
        )

    @staticmethod
    def _metrics(xy, reward_fwd, reward_ctrl, x_velocity, y_velocity) -> dict[str, jax.Array]:
        return {
            "reward_fwd": reward_fwd,
            "reward_ctrl": reward_ctrl,
            "x_position": xy[0],
            "y_position": xy[1],
            "distance_from_origin": jnp.linalg.norm(xy),
            "x_velocity": x_velocity,
            "y_velocity": y_velocity,
        }

    @property
    def observation_size(self) -> int:
        # Brax's default runs an un-jitted reset to find out (~17 s for MJX on CPU).
        n_pos = self.sys.q_size() - (2 if self._exclude_current_positions_from_observation else 0)
        return n_pos + self.sys.qd_size()

    def _get_obs(self, pipeline_state: base.State) -> jax.Array:
        qpos = pipeline_state.q
        if self._exclude_current_positions_from_observation:
            qpos = qpos[2:]
        return jnp.concatenate([qpos, pipeline_state.qd])

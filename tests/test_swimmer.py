"""The MJX Swimmer (``envs.swimmer``) against MuJoCo C and Brax's generalized Swimmer.

Fixed open-loop gaits ``a_t = A * [sin(2 pi t / 30), sin(2 pi t / 30 - pi / 4)]`` for 200 env
steps (800 physics steps, 8 s) from qpos = qvel = 0 (zero reset noise), with ``A = 0.5``
("free": the joints stay inside their +-100 deg range) and ``A = 1`` ("limits": the joints hit
their limits, so the limit constraint is active). Measured on CPU (MJX float32, MuJoCo C
float64; ``python tests/test_swimmer.py`` prints them again):

=======  ===============  ===============  =========================
gait     total reward: C  MJX              Brax generalized
=======  ===============  ===============  =========================
free     29.4445          29.4445 (+1e-6)  29.4445 (+5e-7)
limits   26.5135          26.5136 (+5e-6)  27.9425 (+5.4 %)
=======  ===============  ===============  =========================

max |qpos - qpos_C| over the trajectory: MJX 4.4e-6 (free), 7.3e-6 (limits); Brax 4.0e-6
(free), 9.9e-2 (limits). Max per-step |reward - reward_C|: MJX 3e-6 / 1.4e-5; Brax 4e-6 /
0.25 (per-step reward rms 0.56 / 1.25). Mean x velocity: 0.147 m/s (free), MJX 0.133 vs Brax
0.140 m/s (limits).

So MJX reproduces MuJoCo C to float32 round-off. Brax's generalized pipeline uses the same
inertia-box fluid formula (``brax/fluid.py``) and matches too while no constraint is active;
its joint-limit constraint is evidently solved differently from MuJoCo's (the two only part
once a limit is hit), which moves the trajectory by a few percent. A ``[sin, cos]`` gait with
T = 20 swims almost nowhere (C: total reward 0.235, i.e. +1 cm in 8 s; Brax: 0.251), too
small a signal to compare in relative terms, hence this gait (0.13-0.15 m/s forward).

Tolerances (CPU float32 round-off differs between machines, hence ~100x margins where the
pipelines agree): MJX vs C qpos 1e-3, per-step reward 1e-3, total reward 0.1 %; Brax vs MJX
total reward and mean velocity 0.1 % on "free" and 20 % with the same sign on "limits".

Brax 0.14.2's ``brax/fluid.py`` calls ``jnp.clip(..., a_min=...)``, which JAX 0.10 removed,
so its Swimmer does not trace as shipped; ``_BraxClipShim`` patches that one call while the
reference rollout is traced.
"""

from __future__ import annotations

import importlib
import inspect

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from demoppo_jax import envs  # noqa: F401  (registers the other envs; swimmer is imported explicitly below)
from demoppo_jax.envs import registry
from demoppo_jax.envs.swimmer import Swimmer, load_mj_model
from demoppo_jax.envs.swimmer.swimmer import METRIC_KEYS

N_STEPS = 200
PERIOD = 30  # env steps per gait cycle (1.2 s)
PHASE = -np.pi / 4  # the second rotor lags the first: a wave travelling head -> tail
GAITS = {"free": 0.5, "limits": 1.0}  # name -> amplitude A
CTRL_COST = 1e-4
N_FRAMES = 4
DT = 0.01 * N_FRAMES


def gait(amplitude: float) -> np.ndarray:
    t = np.arange(N_STEPS)
    w = 2 * np.pi * t / PERIOD
    return (amplitude * np.stack([np.sin(w), np.sin(w + PHASE)], -1)).astype(np.float32)


def reward_from_qpos(qpos: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Gym's per-step reward from a qpos trajectory that starts at x = 0."""
    x = np.concatenate([[0.0], qpos[:, 0]])
    return np.diff(x) / DT - CTRL_COST * np.sum(np.square(actions), -1)


def make_rollout(env):
    """jit(scan(env.step)): per step (qpos, obs, reward, done, metrics) under ``actions``."""

    def rollout(state, actions):
        def body(s, a):
            s = env.step(s, a)
            return s, (s.pipeline_state.q, s.obs, s.reward, s.done, s.metrics)

        return jax.lax.scan(body, state, actions)[1]

    return jax.jit(rollout)


def c_rollout(actions: np.ndarray) -> np.ndarray:
    """MuJoCo C (float64) qpos after each env step."""
    m = load_mj_model()
    d = mujoco.MjData(m)
    out = []
    for a in actions:
        d.ctrl[:] = a
        for _ in range(N_FRAMES):
            mujoco.mj_step(m, d)
        out.append(d.qpos.copy())
    return np.array(out)


class _BraxClipShim:
    """``jax.numpy`` for ``brax.fluid`` with the removed ``clip(a_min=, a_max=)`` spelling."""

    def __getattr__(self, name):
        return getattr(jnp, name)

    @staticmethod
    def clip(x, a_min=None, a_max=None, **kw):
        return jnp.clip(x, min=kw.pop("min", a_min), max=kw.pop("max", a_max), **kw)


def brax_generalized_rollouts(gaits: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """qpos and reward of Brax's own (generalized-backend) Swimmer under each gait."""
    import brax.fluid
    from brax.envs.swimmer import Swimmer as BraxSwimmer

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(brax.fluid, "jp", _BraxClipShim())
        env = BraxSwimmer(reset_noise_scale=0.0, backend="generalized")
        state = jax.jit(env.reset)(jax.random.PRNGKey(0))
        rollout = make_rollout(env)
        out = {}
        for name, actions in gaits.items():
            q, _, r, _, _ = rollout(state, jnp.asarray(actions))
            out[name] = (np.asarray(q), np.asarray(r))
    return out


def measure() -> dict:
    gaits = {name: gait(amp) for name, amp in GAITS.items()}
    env = registry.make("swimmer", reset_noise_scale=0.0)
    state0 = jax.jit(env.reset)(jax.random.PRNGKey(0))
    rollout = make_rollout(env)
    brax_out = brax_generalized_rollouts(gaits)
    res = {"state0": state0, "gaits": {}}
    for name, actions in gaits.items():
        q, obs, r, done, metrics = jax.device_get(rollout(state0, jnp.asarray(actions)))
        q_c = c_rollout(actions)
        q_b, r_b = brax_out[name]
        res["gaits"][name] = dict(
            actions=actions,
            mjx=dict(qpos=q, obs=obs, reward=r, done=done, metrics=metrics),
            c=dict(qpos=q_c, reward=reward_from_qpos(q_c, actions)),
            brax=dict(qpos=q_b, reward=r_b),
        )
    return res


@pytest.fixture(scope="module")
def results():
    return measure()


def test_registry_and_config():
    importlib.import_module("demoppo_jax.envs.swimmer")  # a second import must not re-register
    assert "swimmer" in envs.registry.names()
    cfg = envs.registry.default_config("swimmer")
    assert cfg["episode_length"] == 1000
    # default_config() is the one place a default lives: no constructor keyword has its own
    params = inspect.signature(Swimmer.__init__).parameters
    assert list(params) == ["self", "overrides"], list(params)
    assert params["overrides"].kind is inspect.Parameter.VAR_KEYWORD
    error = r"unknown config key\(s\) \['ctrl_cost'\] for environment 'swimmer'; valid keys: \["
    with pytest.raises(ValueError, match=error + ".*'ctrl_cost_weight'"):
        Swimmer(ctrl_cost=1.0)
    cfg["ctrl_cost_weight"] = 123.0  # fresh dict each call
    assert envs.swimmer.default_config()["ctrl_cost_weight"] == 1e-4


def test_reset_and_step_shapes(results):
    env = envs.registry.make("swimmer")
    assert (env.backend, env.observation_size, env.action_size) == ("mjx", 8, 2)
    env_xy = envs.registry.make("swimmer", exclude_current_positions_from_observation=False)
    assert env_xy.observation_size == 10
    assert env.dt == pytest.approx(0.04)

    states = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(1), 2))
    assert states.obs.shape == (2, 8) and states.reward.shape == states.done.shape == (2,)
    assert set(states.metrics) == set(METRIC_KEYS)
    q = np.asarray(states.pipeline_state.q)
    assert q.shape == (2, 5) and np.all(np.abs(q) <= 0.1) and np.all(q != 0)
    assert not np.allclose(q[0], q[1])  # independent noise per key
    assert np.all(np.isfinite(np.asarray(states.obs)))

    s0 = results["state0"]
    np.testing.assert_array_equal(np.asarray(s0.pipeline_state.q), np.zeros(5))
    for g in results["gaits"].values():
        out = g["mjx"]
        assert out["obs"].shape == (N_STEPS, 8) and out["reward"].shape == (N_STEPS,)
        assert set(out["metrics"]) == set(METRIC_KEYS)
        np.testing.assert_array_equal(out["done"], 0.0)
        for leaf in [out["obs"], out["reward"], *out["metrics"].values()]:
            assert np.all(np.isfinite(leaf))
        # obs = qpos[2:], qvel; reward = its logged terms
        np.testing.assert_array_equal(out["obs"][:, :3], out["qpos"][:, 2:])
        m = out["metrics"]
        np.testing.assert_allclose(out["reward"], m["reward_fwd"] + m["reward_ctrl"], atol=1e-6)
        np.testing.assert_allclose(m["x_position"], out["qpos"][:, 0])
        ctrl = -CTRL_COST * np.sum(np.square(g["actions"]), -1)
        np.testing.assert_allclose(m["reward_ctrl"], ctrl, rtol=1e-5)


@pytest.mark.parametrize("name", sorted(GAITS))
def test_mjx_matches_mujoco_c(results, name):
    g = results["gaits"][name]
    q, q_c = g["mjx"]["qpos"], g["c"]["qpos"]
    assert np.abs(q - q_c).max() < 1e-3
    total, total_c = g["mjx"]["reward"].sum(), g["c"]["reward"].sum()
    assert total_c > 10.0  # the gait swims forward (~0.13-0.15 m/s)
    assert total == pytest.approx(total_c, rel=1e-3)
    np.testing.assert_allclose(g["mjx"]["reward"], g["c"]["reward"], atol=1e-3)


@pytest.mark.parametrize("name, rel", [("free", 1e-3), ("limits", 0.2)])
def test_mjx_matches_brax_generalized(results, name, rel):
    g = results["gaits"][name]
    total, total_b = g["mjx"]["reward"].sum(), g["brax"]["reward"].sum()
    assert np.all(np.isfinite(g["brax"]["qpos"]))
    assert np.sign(total) == np.sign(total_b)
    assert total == pytest.approx(total_b, rel=rel)
    mean_v = g["mjx"]["metrics"]["x_velocity"].mean()
    mean_v_b = g["brax"]["qpos"][-1, 0] / (N_STEPS * DT)
    assert mean_v == pytest.approx(mean_v_b, rel=rel)


if __name__ == "__main__":
    res = measure()
    for name, g in res["gaits"].items():
        r = {k: g[k]["reward"].sum() for k in ("c", "mjx", "brax")}
        err = {k: np.abs(g[k]["qpos"] - g["c"]["qpos"]).max() for k in ("mjx", "brax")}
        print(
            f"{name:7s} total reward C {r['c']:.4f}  MJX {r['mjx']:.4f}  Brax-gen {r['brax']:.4f}"
            f"  | max|qpos-C|  MJX {err['mjx']:.2e}  Brax-gen {err['brax']:.2e}"
        )


def test_solver_budget_steps_a_random_rollout_bit_identically():
    """``solver_iterations=2, ls_iterations=8`` (the attribution runs' budget) gives the XML's
    (8, 50) results bit for bit on random actions that hit the joint limits; 1 and 4 do not."""
    opt = Swimmer().sys.opt
    assert (opt.iterations, opt.ls_iterations) == (8, 50)
    n, steps = 8, 120

    def rollout(**budget):
        env = registry.make("swimmer", **budget)
        state = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), n))
        actions = jax.random.uniform(jax.random.PRNGKey(1), (steps, n, 2), minval=-1, maxval=1)

        def body(s, a):
            s = jax.vmap(env.step)(s, a)
            return s, s.obs

        return np.asarray(jax.jit(lambda s: jax.lax.scan(body, s, actions)[1])(state))

    default = rollout()
    joints = np.degrees(np.abs(default[:, :, 1:3]))
    assert (joints > 99.0).mean() > 0.01  # the limits (100 deg) are active
    np.testing.assert_array_equal(rollout(solver_iterations=2, ls_iterations=8), default)
    assert np.abs(rollout(solver_iterations=1, ls_iterations=4) - default).max() > 1e-3
    with pytest.raises(ValueError, match="swimmer: solver_iterations must be an integer >= 1"):
        Swimmer(solver_iterations=0)

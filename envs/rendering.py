"""Offscreen MuJoCo rendering of env states: MjData from a pose or an MJX state, RGB frames.

Rendering needs an OpenGL backend: set ``MUJOCO_GL=egl`` (or ``osmesa``) on a headless machine,
before ``mujoco`` is first imported.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence

import mujoco
import numpy as np


def available() -> tuple[bool, str]:
    """(whether this process can make a renderer, why not). MuJoCo picks its OpenGL backend from
    ``MUJOCO_GL`` when first imported; GLFW (the default) needs a display, and a second GLFW
    attempt after a failed one can abort the process, so check before rendering."""
    backend = mujoco.GLContext.__module__.rsplit(".", 1)[-1]
    if backend == "glfw" and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False, "no display for GLFW: set MUJOCO_GL=egl (or osmesa) before importing mujoco"
    return True, ""


def posed(
    model: mujoco.MjModel,
    qpos: Sequence[float] | np.ndarray | None = None,
    mocap_pos: Mapping[str, Sequence[float]] | None = None,
) -> mujoco.MjData:
    """New ``MjData`` at the model's reference pose, its first ``len(qpos)`` joint positions set
    to ``qpos`` and each named mocap body moved to its position, after ``mj_forward``."""
    data = mujoco.MjData(model)
    if qpos is not None:
        q = np.asarray(qpos)
        data.qpos[: q.size] = q
    for body, pos in (mocap_pos or {}).items():
        data.mocap_pos[model.body_mocapid[model.body(body).id]] = pos
    mujoco.mj_forward(model, data)
    return data


def from_mjx(model: mujoco.MjModel, state, data: mujoco.MjData | None = None) -> mujoco.MjData:
    """``data`` (a new ``MjData`` if None) holding an unbatched MJX state's joint positions and
    velocities and its mocap poses, after ``mj_forward``."""
    data = mujoco.MjData(model) if data is None else data
    data.qpos[:] = np.asarray(state.qpos)
    data.qvel[:] = np.asarray(state.qvel)
    if model.nmocap:
        data.mocap_pos[:] = np.asarray(state.mocap_pos)
        data.mocap_quat[:] = np.asarray(state.mocap_quat)
    mujoco.mj_forward(model, data)
    return data


def frames(
    renderer: mujoco.Renderer, datas: Iterable[mujoco.MjData], camera: int | str = -1
) -> list[np.ndarray]:
    """One RGB frame (H, W, 3 uint8) per ``MjData`` of ``datas``, in order, seen from ``camera``
    (a name or an index; -1: the free camera). ``datas`` may be a generator that steps an
    episode: each item is drawn before the next one is asked for."""
    out = []
    for data in datas:
        renderer.update_scene(data, camera=camera)
        out.append(renderer.render())
    return out


def render(
    model: mujoco.MjModel,
    datas: Iterable[mujoco.MjData],
    height: int,
    width: int,
    camera: int | str = -1,
) -> list[np.ndarray]:
    """``frames`` through a new ``height`` x ``width`` renderer, closed afterwards."""
    with mujoco.Renderer(model, height, width) as renderer:
        return frames(renderer, datas, camera)

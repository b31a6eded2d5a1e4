"""Renders the JAKA scene with the fixed ``overview`` camera of scene.xml.

    MUJOCO_GL=egl python -m envs.jaka.picture docs/images/jaka.png

(MUJOCO_GL must be set before mujoco is first imported: EGL or OSMesa on a headless machine.)
"""

from __future__ import annotations

import os
import sys

import mujoco
import numpy as np

from demoppo_jax.envs import rendering
from demoppo_jax.envs.jaka import constants as C

# tool tip 0.1 m above a button at (0.1, 0.45), pointing down (IK on this model)
REACH_QPOS = (1.1, 0.4905, -1.1366, -0.9247, -1.5708, 0.1419)


def render_scene(
    qpos=REACH_QPOS,
    button=(0.1, 0.45, 0.0),
    obstacle=(-0.4, 0.42, C.OBSTACLE_HEIGHT),
    height: int = 720,
    width: int = 960,
    camera: str = "overview",
) -> np.ndarray:
    m = mujoco.MjModel.from_xml_path(str(C.SCENE_XML))
    m.body_pos[m.body(C.BUTTON_BODY).id] = button
    d = rendering.posed(m, qpos, {C.OBSTACLE_BODY: obstacle})
    return rendering.render(m, [d], height, width, camera)[0]


def main(path: str = "docs/images/jaka.png") -> None:
    import mediapy

    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    mediapy.write_image(path, render_scene())
    print(f"wrote {path}")


if __name__ == "__main__":
    main(*sys.argv[1:])

"""Names, paths and reference numbers of the JAKA Zu 7 model (see shared/robots/ROBOTS.md)."""

from __future__ import annotations

from pathlib import Path

XML_DIR = Path(__file__).resolve().parent / "xmls"
ROBOT_XML = XML_DIR / "jaka_zu7.xml"  # the arm alone
SCENE_XML = XML_DIR / "scene.xml"  # arm + button + obstacle (the task)

JOINTS = ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")
ACTUATORS = ("act_1", "act_2", "act_3", "act_4", "act_5", "act_6")
# Vendor joint ranges (rad); the position actuators' ctrlrange equals them.
JOINT_RANGES = (
    (-6.28, 6.28),
    (-1.48, 4.62),
    (-3.05, 3.05),
    (-1.48, 4.62),
    (-6.28, 6.28),
    (-6.28, 6.28),
)
MAX_JOINT_VEL = 3.14  # rad/s, every joint (vendor description)

# Arm links with collision geoms (all collide with the obstacle only).
ARM_GEOMS = (
    "link1_column",
    "shoulder",
    "upper_arm",
    "elbow",
    "forearm",
    "wrist1",
    "wrist2",
    "wrist3",
    "tool_shaft",
    "tool_tip",
)
ARM_LINKS = ("link1", "link2", "link3", "link4", "link5", "link6")  # bodies of ARM_GEOMS
TOOL_GEOM = "tool_tip"  # the only geom that touches the button cap
BUTTON_CAP_GEOM = "button_cap"
OBSTACLE_GEOM = "obstacle"

BASE_BODY = "base"
BUTTON_BODY = "button"  # the button's base disk (static; the env sets its body_pos per episode)
OBSTACLE_BODY = "obstacle"  # mocap: the moving capsule
BUTTON_JOINT = "button_press"
FLANGE_SITE = "flange"
TOOL_SITE = "tool"  # tip of the pusher, 0.06 m beyond the flange along the flange normal
BUTTON_SITE = "button"  # centre of the cap's top face

BASE_HEIGHT = 0.2  # arm base above the floor (original scene)
BUTTON_TRAVEL = 0.01  # m, cap travel
OBSTACLE_HEIGHT = 0.3  # obstacle centre above the floor (a 0.6 m tall capsule on the floor)

# Forward kinematics at q = 0 in the base frame (ROBOTS.md, from the standard DH of the Zu 7).
FK_ZERO = {
    "joint_2": (0.0, 0.0, 0.120),
    "joint_3": (0.36, 0.0, 0.120),
    "joint_4": (0.6635, 0.115, 0.120),
    "flange": (0.6635, 0.008, 0.0066),
}

# Home pose: tool tip at world (0, 0.2, 0.7) pointing straight down, clear of the obstacle's sweep
# (>= 0.09 m from every obstacle position; found by IK on this model).
HOME_QPOS = (0.9581, 1.4604, -0.7881, 4.0401, -1.5708, 0.0)

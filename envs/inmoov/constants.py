"""InMoov constants: model files, joint names and the reference numbers of ROBOTS.md."""

from __future__ import annotations

import os

XML_DIR = os.path.join(os.path.dirname(__file__), "xmls")
ROBOT_XML = os.path.join(XML_DIR, "inmoov.xml")  # robot only (opens in the MuJoCo viewer)
SCENE_XML = os.path.join(XML_DIR, "scene.xml")  # robot + floor, lights, cameras, tomato

# Names in the model.
TIP_SITE = "index_tip"  # right index fingertip (0.030 m beyond right_index3)
TIP_GEOM = "right_index_tip_geom"  # distal phalanx capsule, the only robot geom that can touch
TOMATO_BODY = "tomato"  # mocap body; the env moves it at reset
TOMATO_GEOM = "tomato"
CAMERAS = ("front_right", "front")  # fixed cameras of scene.xml

# The 53 revolute joints (= the 53 position actuators, same names and order as in the model).
TORSO_JOINTS = ("waist_rotate", "waist_lean")
HEAD_JOINTS = (
    "head_tilt",
    "head_updown",
    "head_leftright",
    "jaw",
    "eyes_updown",
    "eye_leftright",
    "left_eye_leftright",
)
# InMoov naming: "bicep" is the elbow, "hand" the wrist (forearm roll)
_ARM = ("shoulder_side", "shoulder_up", "bicep_rotate", "bicep", "hand")
_HAND = (
    "thumb1",
    "thumb",
    "thumb3",
    "index1",
    "index",
    "index3",
    "middle1",
    "middle",
    "middle3",
    "ring1",
    "ring",
    "ring3",
    "ring4",
    "pinky1",
    "pinky",
    "pinky3",
    "pinky4",
)
RIGHT_ARM_JOINTS = tuple(f"right_{j}" for j in _ARM)
LEFT_ARM_JOINTS = tuple(f"left_{j}" for j in _ARM)
RIGHT_HAND_JOINTS = tuple(f"right_{j}" for j in _HAND)
LEFT_HAND_JOINTS = tuple(f"left_{j}" for j in _HAND)
JOINT_NAMES = (
    TORSO_JOINTS
    + HEAD_JOINTS
    + RIGHT_ARM_JOINTS
    + RIGHT_HAND_JOINTS
    + LEFT_ARM_JOINTS
    + LEFT_HAND_JOINTS
)
assert len(JOINT_NAMES) == 53

# Task (ROBOTS.md): top tomato of the original plant, in front of the robot on the right-arm side.
TOMATO_POS = (0.20, 0.35, 1.45)
TOMATO_RADIUS = 0.035

# Reference positions at q = 0 (ROBOTS.md), world frame, metres.
WAIST_ROTATE_Z = 1.152  # height of the waist_rotate axis
WAIST_LEAN_Z = 1.152 + 0.11  # waist_lean is 0.11 m above waist_rotate
RIGHT_SHOULDER_POS = (0.143, 0.0, 1.560)
LEFT_SHOULDER_POS = (-0.143, 0.0, 1.560)
HEAD_TILT_Z = 1.717
SKULL_TOP_Z = 1.89
INDEX_TIP_ZERO_POS = (0.964, 0.03, 1.678)  # right index fingertip in the T-pose

# A joint configuration (rad) that puts the right index fingertip on the nominal tomato centre
# (found by inverse kinematics on this model, 0.2 mm off; fingers straight, other joints 0).
# The arm alone cannot reach the tomato (closest approach 0.15 m): it needs the waist.
REACH_POSE = {
    "waist_rotate": -0.657,
    "waist_lean": 0.409,
    "right_shoulder_side": 0.644,
    "right_shoulder_up": 1.181,
    "right_bicep_rotate": -0.637,
    "right_bicep": -1.551,
    "right_hand": -0.02,
}

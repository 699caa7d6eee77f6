"""The humanoid: names, shape space, forward kinematics and the MJCF builder (no RL code)."""

from sb3_synagent.body.humanoid import HumanoidConfig, build_humanoid, humanoid_model_xml
from sb3_synagent.body.kinematics import Skeleton

__all__ = ["HumanoidConfig", "Skeleton", "build_humanoid", "humanoid_model_xml"]

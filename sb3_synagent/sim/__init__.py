"""Scene composition (humanoids + object + floor, collision groups) and contact queries."""

from sb3_synagent.sim.scene import Scene, SceneConfig

__all__ = ["Scene", "SceneConfig"]

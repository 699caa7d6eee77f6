"""The motion library: clips, datasets, importers, the synthetic generator, quality checks.

No RL code here: this package is usable on its own for data work.
"""

from sb3_synagent.motion.clip import AgentMotion, Clip, MotionFormatError
from sb3_synagent.motion.dataset import Dataset

__all__ = ["AgentMotion", "Clip", "Dataset", "MotionFormatError"]

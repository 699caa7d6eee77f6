"""sb3-synagent: cooperative humanoid manipulation (SynAgent) as a Stable-Baselines3 plugin."""

__version__ = "0.4.0.dev0"

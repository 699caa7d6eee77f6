"""``make_selfplay_env``: ``n_envs`` scenes of a named environment as one self-play VecEnv."""

from __future__ import annotations

import functools
from typing import Any

from sb3_synagent.envs.registry import make_scene
from sb3_synagent.wrappers.selfplay import SelfPlayVecEnv


def make_selfplay_env(
    env_id: str,
    n_envs: int = 1,
    env_kwargs: dict[str, Any] | None = None,
    seed: int | None = None,
    threads: int = 0,
) -> SelfPlayVecEnv:
    """``n_envs`` scenes of ``env_id`` (see :data:`sb3_synagent.envs.SCENES`), seeded
    ``seed, seed + 1, ...`` on their first reset."""
    if n_envs < 1:
        raise ValueError(f"n_envs must be at least 1, got {n_envs}")
    fn = functools.partial(make_scene, env_id, **(env_kwargs or {}))
    vec = SelfPlayVecEnv([fn] * n_envs, threads=threads)
    if seed is not None:
        vec.seed(seed)
    return vec

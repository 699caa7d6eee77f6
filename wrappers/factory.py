"""``make_selfplay_env``: ``n_envs`` scenes of a named environment as one self-play VecEnv."""

from __future__ import annotations

import functools
from typing import Any

from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from sb3_synagent.envs.registry import make_scene
from sb3_synagent.wrappers.selfplay import SelfPlayVecEnv
from sb3_synagent.wrappers.sharded import ShardedVecEnv

_PROCESSES = 1


def set_scene_processes(n: int) -> None:
    """The processes of every later :func:`make_selfplay_env` made without ``processes``
    (the CLI's ``--scene-processes``)."""
    global _PROCESSES
    if n < 1:
        raise ValueError(f"scene processes must be at least 1, got {n}")
    _PROCESSES = int(n)


def make_selfplay_env(
    env_id: str,
    n_envs: int = 1,
    env_kwargs: dict[str, Any] | None = None,
    seed: int | None = None,
    threads: int | None = None,
    processes: int | None = None,
    backend: str = "mujoco",
    device: str = "cpu",
) -> VecEnv:
    """``n_envs`` scenes of ``env_id`` (see :data:`sb3_synagent.envs.SCENES`), seeded
    ``seed, seed + 1, ...`` on their first reset: a :class:`SelfPlayVecEnv`, or with
    ``processes`` > 1 a :class:`ShardedVecEnv` of that many shards (each a process; the same
    observations, rewards and terminations). ``processes`` None: :func:`set_scene_processes`'s
    (1 unless set). ``backend`` ``warp``: the ``n_envs`` scenes batched on MuJoCo Warp on
    ``device`` (:class:`~sb3_synagent.wrappers.warp_vec.WarpSelfPlayVecEnv`)."""
    if n_envs < 1:
        raise ValueError(f"n_envs must be at least 1, got {n_envs}")
    fn = functools.partial(make_scene, env_id, **(env_kwargs or {}))
    if backend == "warp":
        from sb3_synagent.wrappers.warp_vec import WarpSelfPlayVecEnv

        warp = WarpSelfPlayVecEnv(fn, n_envs, device)
        if seed is not None:
            warp.seed(seed)
        return warp
    if backend != "mujoco":
        raise ValueError(f"backend '{backend}': not one of mujoco, warp")
    processes = min(_PROCESSES if processes is None else processes, n_envs)
    vec: VecEnv
    if processes > 1:
        vec = ShardedVecEnv([fn] * n_envs, processes)
    else:
        vec = SelfPlayVecEnv([fn] * n_envs, threads=threads)
    if seed is not None:
        vec.seed(seed)
    return vec

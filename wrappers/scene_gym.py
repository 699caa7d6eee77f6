"""Scenes as Gymnasium envs, so SB3's ``DummyVecEnv`` / ``SubprocVecEnv`` can step them.

:class:`SceneGymEnv` is one PettingZoo scene as a ``gym.Env`` whose observation is its
slots' stacked Dict (``"obs"`` ``(N, D + N)``: own observation + one-hot id, ``"state"`` ``(N,
S)``), its action ``(N, A)``, its reward the agents' mean (each agent's in
``info["rewards"]``). :class:`SlotsVecEnv` turns any ``VecEnv`` of those back into ``K * N``
slots, exactly like :class:`~sb3_synagent.wrappers.SelfPlayVecEnv` (same observations,
``terminal_observation``, ``TimeLimit.truncated`` and per-slot ``episode`` records), so the
same policy trains on either. On a machine with many cores ``SubprocVecEnv`` spreads the
scenes over processes; on 2 cores it is slower (see ``benchmarks/training_throughput.py``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper

from sb3_synagent.wrappers.selfplay import slot_observations, slot_space


class SceneGymEnv(gym.Env):
    """:param make: builds the ``ParallelEnv`` scene (in the worker process, for Subproc)"""

    def __init__(self, make: Callable[[], ParallelEnv]):
        self.scene = make()
        self.agents = list(self.scene.possible_agents)
        n = len(self.agents)
        slot = slot_space(self.scene)
        act = self.scene.action_space(self.agents[0])
        self.observation_space = spaces.Dict(
            {k: spaces.Box(-np.inf, np.inf, (n,) + slot[k].shape, np.float32) for k in slot}
        )
        self.action_space = spaces.Box(
            np.broadcast_to(act.low, (n,) + act.shape),
            np.broadcast_to(act.high, (n,) + act.shape),
            dtype=np.float32,
        )

    def _obs(self, obs: dict) -> dict[str, np.ndarray]:
        return {k: np.ascontiguousarray(v) for k, v in slot_observations(self.scene, obs).items()}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs, infos = self.scene.reset(seed=seed, options=options)
        return self._obs(obs), {"agents": [dict(infos.get(a, {})) for a in self.agents]}

    def step(self, action):
        obs, rew, term, trunc, infos = self.scene.step(
            {a: action[i] for i, a in enumerate(self.agents)}
        )
        rewards = np.array([float(rew.get(a, 0.0)) for a in self.agents])
        terminated = any(bool(term.get(a, False)) for a in self.agents)
        truncated = any(bool(trunc.get(a, False)) for a in self.agents) and not terminated
        info = {"rewards": rewards, "agents": [dict(infos.get(a, {})) for a in self.agents]}
        done = terminated or truncated or not self.scene.agents
        return self._obs(obs), float(rewards.mean()), done and not truncated, truncated, info

    def env_method_scene(self, name: str, *args: Any, **kwargs: Any) -> Any:
        return getattr(self.scene, name)(*args, **kwargs)

    def scene_attr(self, name: str) -> Any:
        return getattr(self.scene, name)

    def set_scene_attr(self, name: str, value: Any) -> None:
        setattr(self.scene, name, value)

    def close(self) -> None:
        self.scene.close()


class SlotsVecEnv(VecEnvWrapper):
    """``K`` :class:`SceneGymEnv` s in any ``VecEnv`` as ``K * N`` slots of one policy."""

    def __init__(self, venv: VecEnv):
        space = venv.observation_space
        self.n_agents = space["obs"].shape[0]
        obs = spaces.Dict(
            {k: spaces.Box(-np.inf, np.inf, space[k].shape[1:], np.float32) for k in space.spaces}
        )
        act = venv.action_space
        super().__init__(venv, obs, spaces.Box(act.low[0], act.high[0], dtype=np.float32))
        self.num_envs = venv.num_envs * self.n_agents
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, int)
        self._starts = np.full(venv.num_envs, time.perf_counter())

    def _flat(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {k: v.reshape((-1,) + v.shape[2:]) for k, v in obs.items()}

    def reset(self):
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._starts[:] = time.perf_counter()
        return self._flat(self.venv.reset())

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(
            np.asarray(actions).reshape(
                (self.venv.num_envs, self.n_agents) + self.action_space.shape
            )
        )

    def step_wait(self):
        obs, _, dones, scene_infos = self.venv.step_wait()
        n = self.n_agents
        rewards = np.concatenate([i["rewards"] for i in scene_infos]).astype(np.float32)
        self._returns += rewards
        self._lengths += 1
        infos = []
        for k, info in enumerate(scene_infos):
            for i in range(n):
                slot = k * n + i
                agent_info = dict(info["agents"][i]) if "agents" in info else {}
                if dones[k]:
                    term = info["terminal_observation"]
                    agent_info["terminal_observation"] = {key: term[key][i] for key in term}
                    agent_info["TimeLimit.truncated"] = bool(info.get("TimeLimit.truncated"))
                    agent_info["episode"] = {
                        "r": float(self._returns[slot]),
                        "l": int(self._lengths[slot]),
                        "t": round(time.perf_counter() - self._starts[k], 6),
                    }
                    self._returns[slot], self._lengths[slot] = 0.0, 0
                infos.append(agent_info)
            if dones[k]:
                self._starts[k] = time.perf_counter()
        return self._flat(obs), rewards, np.repeat(dones, n), infos

    def _per_slot(self, indices, fetch) -> list:
        """``fetch(scene indices)`` once per scene, its results spread over the slots."""
        slots = list(self._get_indices(indices))
        scenes = sorted({i // self.n_agents for i in slots})
        by_scene = dict(zip(scenes, fetch(scenes)))
        return [by_scene[i // self.n_agents] for i in slots]

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        return self._per_slot(
            indices,
            lambda scenes: self.venv.env_method(
                "env_method_scene", method_name, *method_args, indices=scenes, **method_kwargs
            ),
        )

    def get_attr(self, attr_name: str, indices=None) -> list:
        return self._per_slot(
            indices, lambda scenes: self.venv.env_method("scene_attr", attr_name, indices=scenes)
        )

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        scenes = sorted({i // self.n_agents for i in self._get_indices(indices)})
        self.venv.env_method("set_scene_attr", attr_name, value, indices=scenes)

"""The self-play ``VecEnv`` of ``backend: "warp"``: K scenes batched on MuJoCo Warp.

:class:`WarpSelfPlayVecEnv` offers what :class:`~sb3_synagent.wrappers.selfplay.
SelfPlayVecEnv` offers (the same Dict spaces, slot ``k * N + i`` for agent ``i`` of scene
``k``, the one-hot ids, the broadcast global state, the teacher and condition groups, a scene
ending as a whole with ``terminal_observation``, ``TimeLimit.truncated`` and ``episode``, the
same ``infos``, ``get_attr("clip_name")`` and the ``env_method`` calls the algorithms and
callbacks make), with the K scenes' physics and terms on the device
(:class:`~sb3_synagent.envs.warp_scenes.WarpScenes`). SB3's ``VecEnv`` API hands numpy arrays
to the rollout buffer: the observations, rewards and dones come to the host once per step
(everything before that stays on the device); infos are Python dicts, one per slot.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from sb3_synagent.envs import actions as act_maps
from sb3_synagent.envs.coop_env import _RULES, CoopManipulationEnv
from sb3_synagent.envs.warp_scenes import WarpScenes
from sb3_synagent.wrappers.selfplay import slot_space

#: the scene methods a VecEnv user calls, answered for the batch (others are refused)
METHODS = (
    "set_clips",
    "set_reward_task",
    "action_convention",
    "action_radians",
    "reference_action",
    "convert_actions",
)


class WarpSelfPlayVecEnv(VecEnv):
    """:param make_template: makes the CPU scene whose configuration and clips are batched
    :param n_scenes: K
    :param device: where the worlds and terms live (``cpu``, ``cuda``, ``cuda:N``)"""

    def __init__(self, make_template: Callable[[], CoopManipulationEnv], n_scenes: int,
                 device: str = "cpu"):  # fmt: skip
        self.template = make_template()
        self.batch = WarpScenes(self.template, n_scenes, device)
        self.n_scenes, self.n_agents = n_scenes, self.template.config.n_agents
        self.agents = list(self.template.possible_agents)
        space = slot_space(self.template)
        super().__init__(
            n_scenes * self.n_agents, space, self.template.action_space(self.agents[0])
        )
        self._ids = np.eye(self.n_agents, dtype=np.float32)
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, int)
        self._starts = np.zeros(n_scenes)
        self._obs: dict[str, np.ndarray] | None = None
        self._actions: np.ndarray | None = None

    # -- slots -----------------------------------------------------------------------------
    def _slots(self, obs, teacher, condition) -> dict[str, np.ndarray]:
        k, n = self.n_scenes, self.n_agents
        own = obs.detach().cpu().numpy().astype(np.float32)
        ids = np.broadcast_to(self._ids, (k, n, n))
        out = {
            "obs": np.concatenate([own, ids], -1).reshape(k * n, -1),
            "state": np.repeat(own.reshape(k, 1, -1), n, 1).reshape(k * n, -1),
        }
        if teacher is not None:
            t = teacher.detach().cpu().numpy().astype(np.float32)
            out["teacher"] = np.concatenate([t, ids], -1).reshape(k * n, -1)
        if condition is not None:
            out["condition"] = (
                condition.detach().cpu().numpy().astype(np.float32).reshape(k * n, -1)
            )
        return out

    def _reset_bookkeeping(self, scenes: np.ndarray) -> None:
        now = time.perf_counter()
        clips, frames = self.batch.clip_names(), self.batch.t.tolist()
        for k in scenes.tolist():
            self._starts[k] = now
            for i in range(self.n_agents):
                slot = k * self.n_agents + i
                self._returns[slot], self._lengths[slot] = 0.0, 0
                self.reset_infos[slot] = {"clip": clips[k], "frame": frames[k]}

    # -- VecEnv API ------------------------------------------------------------------------
    def reset(self):
        seed = self._seeds[0]
        if seed is not None:
            self.batch.generator.manual_seed(int(seed))
        self.batch.reset()
        obs, teacher, condition, *_ = self.batch.observe()
        self._reset_bookkeeping(np.arange(self.n_scenes))
        self._reset_seeds()
        self._reset_options()
        self._obs = self._slots(obs, teacher, condition)
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        k, n = self.n_scenes, self.n_agents
        assert self._actions is not None
        acts = th.as_tensor(self._actions, dtype=th.float32).reshape(k, n, -1)
        previous = self.batch.last_obs
        step = self.batch.step(acts)
        unstable = step.code == len(_RULES)  # the unstable code
        obs = step.obs
        if previous is not None and bool(unstable.any()):
            obs = th.where(unstable[:, None, None], previous, obs)
        slots = self._slots(obs, step.teacher, step.condition)
        rewards = step.rewards.detach().cpu().numpy().astype(np.float64)
        done = step.done.cpu().numpy()
        truncated = step.truncated.cpu().numpy()
        factors = step.factors.detach().cpu().numpy().tolist()
        labels, success = self.batch.labels(step), step.success.tolist()
        clips, frames = self.batch.clip_names(), self.batch.t.tolist()
        self._returns += rewards.reshape(-1)
        self._lengths += 1
        infos: list[dict[str, Any]] = []
        now = time.perf_counter()
        for w in range(k):
            bad = labels[w] == "unstable"
            for i in range(n):
                info = {} if bad else dict(zip(step.factor_names, factors[w][i]))
                if done[w]:
                    slot = w * n + i
                    info.update(
                        {
                            "success": success[w],
                            "termination": labels[w],
                            "clip": clips[w],
                            "frame": frames[w],
                            "unstable": bad,
                            "terminal_observation": {
                                key: v[slot].copy() for key, v in slots.items()
                            },
                            "TimeLimit.truncated": bool(truncated[w]),
                            "episode": {
                                "r": float(self._returns[slot]),
                                "l": int(self._lengths[slot]),
                                "t": round(now - self._starts[w], 6),
                            },
                        }
                    )
                infos.append(info)
        ended = np.flatnonzero(done)
        if ended.size:
            mask = th.zeros(k, dtype=th.bool, device=self.batch.device)
            mask[th.as_tensor(ended, device=self.batch.device)] = True
            fresh, teacher, condition, *_ = self._reset_worlds(mask)
            again = self._slots(fresh, teacher, condition)
            rows = (ended[:, None] * n + np.arange(n)).reshape(-1)
            for key in slots:
                slots[key][rows] = again[key][rows]
            self._reset_bookkeeping(ended)
        self._obs = slots
        return slots, rewards.reshape(-1).astype(np.float32), np.repeat(done, n), infos

    def _reset_worlds(self, mask: th.Tensor):
        """Reset the worlds of ``mask`` and observe every world (the others' observations of
        this step are kept by the caller)."""
        self.batch.reset(mask)
        return self.batch.observe()

    def close(self) -> None:
        self.template.close()

    # -- attributes and methods ------------------------------------------------------------
    def _scenes(self, indices: VecEnvIndices) -> list[int]:
        return [i // self.n_agents for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        scenes = self._scenes(indices)
        if attr_name == "clip_name":
            names = self.batch.clip_names()
            return [names[k] for k in scenes]
        if attr_name == "reward_task":
            return [self.batch.reward_task for _ in scenes]
        return [getattr(self.template, attr_name) for _ in scenes]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"set_attr('{attr_name}'): the warp backend's scenes are one batch; set it in the "
            "configuration (env_kwargs) instead"
        )

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        scenes = self._scenes(indices)
        if method_name not in METHODS:
            raise AttributeError(
                f"env_method('{method_name}'): not offered by the warp backend (offered: "
                f"{', '.join(METHODS)})"
            )
        if method_name == "set_clips":
            self.batch.set_clips(*method_args, **method_kwargs)
            return [None for _ in scenes]
        if method_name == "set_reward_task":
            self.template.set_reward_task(*method_args, **method_kwargs)  # checks the task
            self.batch.reward_task = self.template.reward_task
            return [None for _ in scenes]
        if method_name in ("action_convention", "action_radians"):
            out = getattr(self.template, method_name)()
            return [out for _ in scenes]
        return [getattr(self, "_" + method_name)(k, *method_args, **method_kwargs) for k in scenes]

    def _next_angles(self, k: int) -> np.ndarray:
        b = self.batch
        t = min(int(b.t[k]) + 1, int(b.bank.lengths[b.clip[k]]) - 1)
        return b.bank.arrays["joint_angles"][b.clip[k], t].double().cpu().numpy()

    def _reference_action(self, k: int) -> np.ndarray:
        env = self.template
        if env.config.action_mode == "residual":
            return np.zeros(self._next_angles(k).shape, np.float32)
        return self._targets_to_actions(k, self._next_angles(k))

    def _targets_to_actions(self, k: int, targets: np.ndarray) -> np.ndarray:
        env = self.template
        sc, conv = env.scene, env.action_convention()
        return act_maps.actions_for_targets(
            targets, conv, self._next_angles(k), sc.ctrl_low, sc.ctrl_high, env._action_space
        )

    def _convert_actions(self, k: int, actions: np.ndarray, convention) -> np.ndarray:
        """Scene ``k``'s ``actions`` of ``convention`` as this env's actions (the same PD
        targets at the current step), as ``CoopManipulationEnv.convert_actions``."""
        env = self.template
        sc = env.scene
        targets = act_maps.pd_targets(
            actions, convention, self._next_angles(k), sc.ctrl_low, sc.ctrl_high,
            env._action_space,
        )  # fmt: skip
        return self._targets_to_actions(k, targets)

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.n_scenes)]

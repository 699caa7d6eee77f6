"""The self-play ``VecEnv``: K PettingZoo scenes of N agents as K*N slots of one SB3 policy.

Slot ``k * N + i`` is agent ``i`` of scene ``k``; every slot is acted by the same policy
(parameter sharing). Each slot observes a Dict: ``"obs"``, its own observation followed by a
one-hot agent id, and ``"state"``, its scene's global state (for a centralised critic). A scene
ends as a whole: when its episode ends every one of its slots is done, gets its
``terminal_observation`` (and ``TimeLimit.truncated`` when cut by a time limit) and an
``episode`` record (``r``, ``l``, ``t``) that SB3's logger reads, and the scene resets.

Scenes of :class:`CoopManipulationEnv` are stepped in arrays (the batched path: actions set
scene after scene, the physics of all scenes, then each scene's observation, rewards and
terminations), the PettingZoo ``step`` of each scene being the reference path (``batched=
False``; the same numbers, a test). ``threads=n`` splits the scenes' physics between the
calling thread and ``n - 1`` others (``mj_step`` releases the GIL), by default 2 where the
process may use 2 cores (what that gains: ``docs/results/throughput.md``).
:class:`~sb3_synagent.wrappers.sharded.ShardedVecEnv` splits the scenes across processes
instead.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from sb3_synagent.envs.coop_env import CoopManipulationEnv

_PHYSICS_THREADS: int | None = None


def default_physics_threads() -> int:
    """2 where this process may run on 2 or more cores, else 1 (the GIL-holding rest of the
    step stays on one thread whatever the count)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return min(2, cores)


def set_physics_threads(n: int | None) -> None:
    """The threads of every later :class:`SelfPlayVecEnv` made without ``threads`` (the CLI's
    ``--physics-threads``; None: :func:`default_physics_threads` again)."""
    global _PHYSICS_THREADS
    if n is not None and n < 1:
        raise ValueError(f"physics threads must be at least 1, got {n}")
    _PHYSICS_THREADS = None if n is None else int(n)


def physics_threads_setting() -> int | None:
    """What :func:`set_physics_threads` last set (None: the default)."""
    return _PHYSICS_THREADS


def slot_space(scene: ParallelEnv) -> spaces.Dict:
    """What one slot of ``scene`` observes: ``"obs"`` (own observation + one-hot agent id)
    and ``"state"`` (the scene's global state); with a teacher observation group
    (``teacher_obs_terms``) also ``"teacher"`` (that observation + the one-hot id: what a
    teacher trained on these slots read as its ``"obs"``), with ``condition_terms`` also
    ``"condition"`` (those terms, not normalised by the runs' ``VecNormalize``)."""
    agents = list(scene.possible_agents)
    own, n = scene.observation_space(agents[0]), len(agents)
    low = np.concatenate([np.broadcast_to(own.low, own.shape), np.zeros(n)])
    high = np.concatenate([np.broadcast_to(own.high, own.shape), np.ones(n)])
    groups = {
        "obs": spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32),
        "state": spaces.Box(-np.inf, np.inf, scene.state_space.shape, np.float32),
    }
    teacher = int(getattr(scene, "teacher_obs_dim", 0))
    if teacher:
        groups["teacher"] = spaces.Box(-np.inf, np.inf, (teacher + n,), np.float32)
    condition = int(getattr(scene, "condition_dim", 0))
    if condition:
        groups["condition"] = spaces.Box(-np.inf, np.inf, (condition,), np.float32)
    return spaces.Dict(groups)


def slot_observations(scene: ParallelEnv, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Every slot's observation of ``scene`` stacked (see :func:`slot_arrays`)."""
    own = np.stack([np.asarray(obs[a], np.float32) for a in scene.possible_agents])
    return slot_arrays(own, scene.state(), *_groups(scene))


def _groups(scene: ParallelEnv) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The scene's teacher and condition groups (None where it has none)."""
    out = []
    for name in ("teacher_observation", "condition_observation"):
        get = getattr(scene, name, None)
        out.append(get() if get is not None else None)
    return out[0], out[1]


def slot_arrays(
    own: np.ndarray,
    state: np.ndarray,
    teacher: np.ndarray | None = None,
    condition: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The slots of one scene from its agents' observations ``(N, D)`` and its state ``(S,)``:
    ``"obs"`` ``(N, D + N)`` (with the one-hot ids), ``"state"`` ``(N, S)`` (a broadcast view:
    one state for all slots), and ``"teacher"`` ``(N, D_t + N)`` from the teacher group's
    observations ``(N, D_t)`` and ``"condition"`` ``(N, D_c)`` where given."""
    n = len(own)
    state = np.asarray(state, np.float32)
    ids = np.eye(n, dtype=np.float32)
    out = {
        "obs": np.concatenate([np.asarray(own, np.float32), ids], 1),
        "state": np.broadcast_to(state, (n,) + state.shape),
    }
    if teacher is not None:
        out["teacher"] = np.concatenate([np.asarray(teacher, np.float32), ids], 1)
    if condition is not None:
        out["condition"] = np.asarray(condition, np.float32)
    return out


class SelfPlayVecEnv(VecEnv):
    """:param env_fns: one callable per scene, each making a ``ParallelEnv`` with the same
        agents, spaces and a ``state()``
    :param threads: threads stepping the scenes' physics (0 or 1: the calling thread; None:
        :func:`set_physics_threads`'s, else :func:`default_physics_threads`)
    :param batched: step scenes of :class:`CoopManipulationEnv` in arrays, their physics on
        the threads (:meth:`_step_batched`); False steps every scene through its PettingZoo
        ``step`` (the reference path; whole scenes on the threads), as other envs always are.
        Both give the same observations, rewards and terminations."""

    def __init__(
        self,
        env_fns: Sequence[Callable[[], ParallelEnv]],
        threads: int | None = None,
        batched: bool = True,
    ):
        self.scenes = [fn() for fn in env_fns]
        if not self.scenes:
            raise ValueError("SelfPlayVecEnv needs at least one scene")
        first = self.scenes[0]
        self.agents = list(first.possible_agents)
        self.n_agents = len(self.agents)
        own = first.observation_space(self.agents[0])
        for k, env in enumerate(self.scenes[1:], 1):
            if (
                list(env.possible_agents) != self.agents
                or env.observation_space(self.agents[0]).shape != own.shape
            ):
                raise ValueError(
                    f"scene {k} differs from scene 0 in its agents or observation "
                    "space; every scene must offer the same slots"
                )
        super().__init__(
            len(self.scenes) * self.n_agents, slot_space(first), first.action_space(self.agents[0])
        )
        if threads is None:
            threads = _PHYSICS_THREADS or default_physics_threads()
        self._threads = max(1, min(threads, len(self.scenes)))
        self._pool = ThreadPoolExecutor(self._threads - 1) if self._threads > 1 else None
        self._batched = batched and all(isinstance(e, CoopManipulationEnv) for e in self.scenes)
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, int)
        self._starts = np.zeros(len(self.scenes))

    # -- observations ----------------------------------------------------------------------
    def _scene_obs(self, k: int, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return slot_observations(self.scenes[k], obs)

    def _stack(self, per_scene: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        return {key: np.concatenate([o[key] for o in per_scene]) for key in per_scene[0]}

    def _map(self, fn, items: Sequence) -> list:
        """``[fn(x) for x in items]``; with threads, item ``i`` on thread ``i % threads``, the
        calling thread taking the first share (one hand-off per thread, not per item)."""
        if self._pool is None:
            return [fn(x) for x in items]
        t = self._threads
        jobs = [self._pool.submit(lambda j: [fn(x) for x in items[j::t]], j) for j in range(1, t)]
        shares = [[fn(x) for x in items[0::t]]] + [job.result() for job in jobs]
        out = [None] * len(items)
        for j, share in enumerate(shares):
            out[j::t] = share
        return out

    # -- VecEnv API ------------------------------------------------------------------------
    def _reset_scene(self, k: int, seed: int | None, options: dict | None):
        obs, infos = self.scenes[k].reset(seed=seed, options=options or None)
        self._starts[k] = time.perf_counter()
        s = slice(k * self.n_agents, (k + 1) * self.n_agents)
        self._returns[s] = 0.0
        self._lengths[s] = 0
        for i, a in enumerate(self.agents):
            self.reset_infos[k * self.n_agents + i] = dict(infos.get(a, {}))
        return self._scene_obs(k, obs)

    def reset(self):
        jobs = [
            (k, self._seeds[k * self.n_agents], self._options[k * self.n_agents])
            for k in range(len(self.scenes))
        ]
        per_scene = self._map(lambda j: self._reset_scene(*j), jobs)
        self._reset_seeds()
        self._reset_options()
        return self._stack(per_scene)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def _step_scene(self, k: int):
        """Scene ``k``'s step through the PettingZoo API (the reference path, and the path of
        scenes that are not :class:`CoopManipulationEnv`)."""
        env = self.scenes[k]
        acts = self._actions[k * self.n_agents : (k + 1) * self.n_agents]
        obs, rew, term, trunc, infos = env.step({a: acts[i] for i, a in enumerate(self.agents)})
        rewards = np.array([float(rew.get(a, 0.0)) for a in self.agents])
        terminated = any(bool(term.get(a, False)) for a in self.agents)
        truncated = any(bool(trunc.get(a, False)) for a in self.agents) and not terminated
        done = terminated or truncated or not env.agents
        out = self._scene_obs(k, obs)
        slot_infos = [dict(infos.get(a, {})) for a in self.agents]
        return out, rewards, done, truncated, slot_infos

    def _step_batched(self) -> list[tuple]:
        """Every scene's step in arrays (:meth:`CoopManipulationEnv.step_array` in its three
        parts): the actions checked and set scene after scene, the physics of all scenes (with
        threads: a share of the scenes per thread, :meth:`_map`; ``mj_step`` releases the
        GIL), then each scene concluded. The Python work of concluding is kept
        out of the physics phase: a thread returning from ``mj_step`` while another runs
        Python would wait for the GIL."""
        n = self.n_agents
        acts = np.asarray(self._actions, np.float64)
        for k, env in enumerate(self.scenes):
            env.apply_actions(env.check_action_array(acts[k * n : (k + 1) * n]))
        stable = self._map(lambda env: env.scene.step(env.config.substeps), self.scenes)
        ends = [env.conclude(ok) for env, ok in zip(self.scenes, stable)]
        return [
            (
                slot_arrays(
                    r.obs, env.state(), env.teacher_observation(), env.condition_observation()
                ),
                r.rewards,
                r.terminated or r.truncated,
                r.truncated,
                r.infos,
            )
            for env, r in zip(self.scenes, ends)
        ]

    def step_wait(self):
        if self._batched:
            results = self._step_batched()
        else:
            results = self._map(self._step_scene, range(len(self.scenes)))
        per_scene, rewards, dones, infos = [], [], [], []
        for k, (obs, rew, done, truncated, slot_infos) in enumerate(results):
            s = slice(k * self.n_agents, (k + 1) * self.n_agents)
            self._returns[s] += rew
            self._lengths[s] += 1
            if done:
                for i, info in enumerate(slot_infos):
                    slot = k * self.n_agents + i
                    info["terminal_observation"] = {key: obs[key][i].copy() for key in obs}
                    info["TimeLimit.truncated"] = truncated
                    info["episode"] = {
                        "r": float(self._returns[slot]),
                        "l": int(self._lengths[slot]),
                        "t": round(time.perf_counter() - self._starts[k], 6),
                    }
                obs = self._reset_scene(
                    k, self._seeds[k * self.n_agents], self._options[k * self.n_agents]
                )
            per_scene.append(obs)
            rewards.append(rew)
            dones += [done] * self.n_agents
            infos += slot_infos
        return (
            self._stack(per_scene),
            np.concatenate(rewards).astype(np.float32),
            np.array(dones),
            infos,
        )

    def close(self) -> None:
        for env in self.scenes:
            env.close()
        if self._pool is not None:
            self._pool.shutdown()

    def _scene_indices(self, indices: VecEnvIndices) -> list[int]:
        return [i // self.n_agents for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.scenes[k], attr_name) for k in self._scene_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for k in sorted(set(self._scene_indices(indices))):
            setattr(self.scenes[k], attr_name, value)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        """Calls the method once per scene; every slot of the scene gets the scene's result."""
        done: dict[int, Any] = {}
        out = []
        for k in self._scene_indices(indices):
            if k not in done:
                done[k] = getattr(self.scenes[k], method_name)(*method_args, **method_kwargs)
            out.append(done[k])
        return out

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [self.scenes[k].render() for k in range(len(self.scenes))]

"""The self-play VecEnv split across processes: K scenes in P contiguous shards.

Shard 0 runs in the calling process, every other shard in a worker process of its own, each a
:class:`SelfPlayVecEnv` of its scenes; a step sends every worker its slots' actions, steps
shard 0 meanwhile and gathers the answers in slot order. Python's GIL then no longer makes
the scenes take turns: each process runs its scenes' physics *and* their observations and
rewards on its own core. Slot ``k * N + i`` is still agent ``i`` of scene ``k``, seeds and
options go to the same scenes as without shards, and a scene's step is the same code, so the
observations, rewards and terminations are those of one :class:`SelfPlayVecEnv` (a test).

A policy can act in the shards too (:meth:`ShardedVecEnv.set_actor`, :meth:`act_async`): each
worker then keeps a copy of an *actor* (any picklable object with ``act(obs, noise) ->
{name: array}``, the key ``"clipped"`` holding the actions to execute, and ``load(weights)``)
and, told a step, runs the actor on its slots' observations with the caller's noise and steps
its scenes in one message. The policy's forward passes then run on every core as well (the
algorithm decides when that gives what the policy would give in one process:
:mod:`sb3_synagent.algos.sharded_rollout`).

Workers start with ``spawn``, as SB3's ``SubprocVecEnv`` may: a script that makes one must
guard its entry point with ``if __name__ == "__main__":``. Processes are for machines with
more cores, where the GIL holds threads back (how they compare on 2 cores:
``docs/results/throughput.md``).
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pettingzoo import ParallelEnv
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper, VecEnv, VecEnvIndices

from sb3_synagent.wrappers.selfplay import SelfPlayVecEnv


def _serve(remote, parent, fns: CloudpickleWrapper) -> None:
    """A worker: one shard, answering (command, data) messages until ``close``."""
    parent.close()
    try:
        vec = SelfPlayVecEnv(fns.var, threads=1)
    except Exception as exc:  # noqa: BLE001 - the caller raises it (a bad dataset, option...)
        remote.send(("error", exc))
        remote.close()
        return
    remote.send(("ok", None))
    actor = None
    while True:
        try:
            cmd, data = remote.recv()
        except (EOFError, KeyboardInterrupt):
            break
        try:
            if cmd == "step":
                remote.send(("ok", vec.step(data)))
            elif cmd == "act":
                if actor is None:
                    raise RuntimeError("act_async before set_actor: this worker has no actor")
                obs, noise = data
                acted = actor.act(obs, noise)
                remote.send(("ok", (vec.step(acted["clipped"]), acted)))
            elif cmd == "actor":
                actor = data.var
                remote.send(("ok", None))
            elif cmd == "load":
                if actor is None:
                    raise RuntimeError("load_actor before set_actor: this worker has no actor")
                actor.load(data)
                remote.send(("ok", None))
            elif cmd == "reset":
                vec._seeds, vec._options = data
                obs = vec.reset()
                remote.send(("ok", (obs, vec.reset_infos)))
            elif cmd == "call":
                name, args, kwargs = data
                remote.send(("ok", getattr(vec, name)(*args, **kwargs)))
            elif cmd == "close":
                vec.close()
                remote.send(("ok", None))
                break
        except Exception as exc:  # noqa: BLE001 - sent back and raised in the caller
            remote.send(("error", exc))
    remote.close()


class ShardedVecEnv(VecEnv):
    """:param env_fns: one callable per scene (picklable: each shard's are sent to its worker)
    :param processes: shards, the calling process's included (at most one per scene)
    :param start_method: multiprocessing's (default ``spawn``: safe with torch's threads)"""

    def __init__(
        self,
        env_fns: Sequence[Callable[[], ParallelEnv]],
        processes: int = 2,
        start_method: str = "spawn",
    ):
        if processes < 1:
            raise ValueError(f"processes must be at least 1, got {processes}")
        if not env_fns:
            raise ValueError("ShardedVecEnv needs at least one scene")
        shards = [list(s) for s in np.array_split(np.arange(len(env_fns)), processes) if len(s)]
        ctx = mp.get_context(start_method)
        self._remotes, self._workers = [], []
        for scenes in shards[1:]:
            remote, child = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[k] for k in scenes])
            worker = ctx.Process(target=_serve, args=(child, remote, fns), daemon=True)
            worker.start()
            child.close()
            self._remotes.append(remote)
            self._workers.append(worker)
        self._closed = False
        self._acted_step: tuple | None = None
        try:  # shard 0 is made while the workers make theirs; each says whether it could
            self.local = SelfPlayVecEnv([env_fns[k] for k in shards[0]], threads=1)
            for remote in self._remotes:
                self._answer(remote)
        except Exception:
            self._shut_down()
            raise
        self.n_agents = self.local.n_agents
        n = self.n_agents
        #: each shard's first slot and slot count
        self._slots = [(s[0] * n, len(s) * n) for s in shards]
        super().__init__(len(env_fns) * n, self.local.observation_space, self.local.action_space)

    # -- messages ----------------------------------------------------------------------
    @staticmethod
    def _answer(remote):
        status, value = remote.recv()
        if status == "error":
            raise value
        return value

    def _call_all(self, cmd: str, per_remote: list) -> list:
        for remote, data in zip(self._remotes, per_remote):
            remote.send((cmd, data))
        return self._answers()

    def _here_and_there(self, here: Callable[[], Any]) -> tuple[Any, list]:
        """``here()`` (shard 0's part) while the workers do theirs, and their answers; if
        ``here`` fails, the answers are still read before its error is raised."""
        try:
            local = here()
        except Exception:
            self._answers()
            raise
        return local, self._answers()

    def _answers(self) -> list:
        """Every worker's answer, in order; all are read before the first error is raised,
        so no answer is left in a pipe to be taken for the next one."""
        got = [remote.recv() for remote in self._remotes]
        for status, value in got:
            if status == "error":
                raise value
        return [value for _, value in got]

    def _part(self, values: Sequence, shard: int) -> list:
        start, count = self._slots[shard]
        return list(values[start : start + count])

    # -- VecEnv API --------------------------------------------------------------------
    def reset(self):
        for i, remote in enumerate(self._remotes, 1):
            remote.send(("reset", (self._part(self._seeds, i), self._part(self._options, i))))
        self.local._seeds = self._part(self._seeds, 0)
        self.local._options = self._part(self._options, 0)
        local, answers = self._here_and_there(lambda: (self.local.reset(), self.local.reset_infos))
        parts = [local, *answers]
        self.reset_infos = [info for _, infos in parts for info in infos]
        self._reset_seeds()
        self._reset_options()
        return {key: np.concatenate([obs[key] for obs, _ in parts]) for key in parts[0][0]}

    def step_async(self, actions: np.ndarray) -> None:
        if self._acted_step is not None:
            raise RuntimeError("step_async while act_async's step is still to be collected")
        actions = np.asarray(actions)
        for i, remote in enumerate(self._remotes, 1):
            start, count = self._slots[i]
            remote.send(("step", actions[start : start + count]))
        start, count = self._slots[0]
        self.local.step_async(actions[start : start + count])

    def step_wait(self):
        if self._acted_step is not None:  # stepped by act_async
            step, self._acted_step = self._acted_step, None
            return step
        local, answers = self._here_and_there(self.local.step_wait)
        return self._merge([local, *answers])

    # -- a policy acting in the shards -------------------------------------------------
    @property
    def shards(self) -> int:
        """The processes stepping the scenes, the calling one included."""
        return len(self._slots)

    def set_actor(self, actor: Any) -> None:
        """Sends every worker its own copy of ``actor`` (pickled once; see the module)."""
        wrapped = CloudpickleWrapper(actor)
        self._call_all("actor", [wrapped] * len(self._remotes))

    def load_actor(self, weights: Any) -> None:
        """``actor.load(weights)`` in every worker (after each policy update)."""
        self._call_all("load", [weights] * len(self._remotes))

    def act_async(self, obs: dict[str, np.ndarray], noise: np.ndarray, actor: Any) -> dict:
        """One step with the policy acting in the shards: each worker runs its actor on its
        slots' rows of ``obs`` and ``noise`` and steps its scenes, while ``actor`` (the
        caller's) does the same for shard 0. Returns the actors' answers in slot order; the
        step's ``(obs, rewards, dones, infos)`` is the next :meth:`step_wait`'s answer, so
        wrappers that leave the actions alone (``VecNormalize``, ``VecMonitor``) process it
        as any step."""
        for i, remote in enumerate(self._remotes, 1):
            start, count = self._slots[i]
            rows = slice(start, start + count)
            remote.send(("act", ({k: v[rows] for k, v in obs.items()}, noise[rows])))
        start, count = self._slots[0]
        rows = slice(start, start + count)

        def here():
            acted = actor.act({k: v[rows] for k, v in obs.items()}, noise[rows])
            self.local.step_async(acted["clipped"])
            return self.local.step_wait(), acted

        local, answers = self._here_and_there(here)
        parts = [local, *answers]
        self._acted_step = self._merge([p[0] for p in parts])
        return {key: np.concatenate([p[1][key] for p in parts]) for key in local[1]}

    @staticmethod
    def _merge(parts: list) -> tuple:
        """Shards' VecEnv steps as one, in slot order."""
        obs = {key: np.concatenate([p[0][key] for p in parts]) for key in parts[0][0]}
        rewards = np.concatenate([p[1] for p in parts])
        dones = np.concatenate([p[2] for p in parts])
        return obs, rewards, dones, [info for p in parts for info in p[3]]

    def close(self) -> None:
        if self._closed:
            return
        self._shut_down()
        self.local.close()

    def _shut_down(self) -> None:
        """Close every worker (those already gone included)."""
        self._closed = True
        for remote in self._remotes:
            try:
                remote.send(("close", None))
                self._answer(remote)
            except (EOFError, BrokenPipeError, OSError):
                pass
        for worker in self._workers:
            worker.join(timeout=10)
            if worker.is_alive():
                worker.terminate()

    # -- attributes and methods, routed to the shards holding the slots ----------------
    def _routed(self, name: str, args: tuple, kwargs: dict, indices: VecEnvIndices) -> list:
        """``name(*args, indices=..., **kwargs)`` of every shard holding some of ``indices``,
        their answers in the order of ``indices``."""
        wanted = list(self._get_indices(indices))
        calls: dict[int, list[int]] = {}  # shard -> its own slot numbers
        for slot in wanted:
            shard = next(i for i, (s, c) in enumerate(self._slots) if s <= slot < s + c)
            calls.setdefault(shard, []).append(slot - self._slots[shard][0])
        for shard, local in calls.items():
            if shard:
                self._remotes[shard - 1].send(("call", (name, args, {**kwargs, "indices": local})))
        answers: dict[int, Any] = {}  # global slot -> answer
        for shard, local in calls.items():
            if shard:
                values = self._answer(self._remotes[shard - 1])
            else:
                values = getattr(self.local, name)(*args, indices=local, **kwargs)
            start = self._slots[shard][0]
            answers.update(zip((start + j for j in local), values or [None] * len(local)))
        return [answers[slot] for slot in wanted]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._routed("get_attr", (attr_name,), {}, indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._routed("set_attr", (attr_name, value), {}, indices)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        return self._routed("env_method", (method_name, *method_args), method_kwargs, indices)

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        images = list(self.local.get_images())
        for remote in self._remotes:
            remote.send(("call", ("get_images", (), {})))
            images += self._answer(remote)
        return images

"""Can one training's rollout use both cores? A probe of overlapping physics with Python.

Three measurements on the benchmark scene of ``training_throughput.py`` (4 duplicated-agent
scenes x 2 agents, no fingers, the same ``CentralValuePolicy``, torch on one thread):

1. the GIL hand-off: 3,000 bare ``mj_step`` calls of a small model, alone and beside a
   thread running Python (each call must take the GIL back to return);
2. the rollout as it is today (policy forward pass + ``SelfPlayVecEnv.step``, physics in
   shares on the default threads), agent-steps/s, no buffer and no update;
3. the rollout in two half-batches of scenes: while a worker thread steps one half's physics
   (every scene and substep in ONE call that holds no GIL: a numba function calling
   MuJoCo's C library through ctypes), the calling thread concludes the other half (its
   observations, rewards, resets) and runs the policy on it; with the calling thread's time
   split into waiting, handing over, concluding and the forward pass.

    python benchmarks/rollout_overlap.py [--scenes 4] [--steps 512]

A probe, not a product path: the ctypes calls bypass the bindings' error translation (a
MuJoCo error would abort the process), and a real half-batch rollout would also have to
split ``VecNormalize`` and the rollout buffer by halves. Results: ``docs/results/throughput.md``.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import tempfile
import threading
import time
import warnings
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numba
import numpy as np
import torch as th
from stable_baselines3.common.utils import obs_as_tensor

_LIB = ctypes.CDLL(
    os.path.join(os.path.dirname(mujoco.__file__), f"libmujoco.so.{mujoco.__version__}")
)


def _c(name: str):
    fn = getattr(_LIB, name)
    fn.argtypes, fn.restype = [ctypes.c_void_p, ctypes.c_void_p], None
    return fn


_STEP, _KIN, _COMPOS, _COMVEL = (
    _c(n) for n in ("mj_step", "mj_kinematics", "mj_comPos", "mj_comVel")
)


@numba.njit(nogil=True)
def step_scenes(models, datas, substeps):  # pragma: no cover - compiled
    """``Scene.step`` of every scene (addresses of mjModel / mjData) in one GIL-free call."""
    for i in range(models.shape[0]):
        for _ in range(substeps):
            _STEP(models[i], datas[i])
        _KIN(models[i], datas[i])
        _COMPOS(models[i], datas[i])
        _COMVEL(models[i], datas[i])


def gil_handoff(steps: int = 3000) -> tuple[float, float]:
    bodies = "".join(
        f"<body pos='0 0 {i}'><freejoint/><geom type='box' size='.1 .1 .1'/></body>"
        for i in range(40)
    )
    xml = f"<mujoco><worldbody>{bodies}<geom type='plane' size='5 5 .1'/></worldbody></mujoco>"
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)

    def run():
        start = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        return time.perf_counter() - start

    alone = run()
    stop = [False]

    def busy():
        x = 0
        while not stop[0]:
            x += 1

    t = threading.Thread(target=busy)
    t.start()
    beside = run()
    stop[0] = True
    t.join()
    return alone, beside


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=4)
    parser.add_argument("--steps", type=int, default=512)
    args = parser.parse_args()
    from training_throughput import ENV, HP  # type: ignore[import-not-found]

    from sb3_synagent.algos import MAPPO
    from sb3_synagent.motion.synthetic import synthesize
    from sb3_synagent.wrappers import make_selfplay_env
    from sb3_synagent.wrappers.selfplay import slot_arrays

    alone, beside = gil_handoff()
    print(f"3,000 mj_step calls: alone {alone:.2f} s, beside a Python thread {beside:.2f} s")
    th.set_num_threads(1)
    warnings.simplefilter("ignore")
    k, steps = args.scenes, args.steps
    with tempfile.TemporaryDirectory() as tmp:
        synthesize(f"{tmp}/d", seed=0, subjects=["agent"], solo_per_subject=2, pairs=0)
        vec = make_selfplay_env(ENV, k, {"dataset": f"{tmp}/d", "action_mode": "residual"}, 0)
        model = MAPPO("CentralValuePolicy", vec, seed=0, device="cpu", **HP)
        model.learn(model.n_steps * vec.num_envs)  # compiled kernels, first resets

        def act(obs):
            with th.no_grad():
                actions, _, _ = model.policy(obs_as_tensor(obs, "cpu"))
            return np.clip(actions.numpy(), -1, 1)

        obs = vec.reset()
        start = time.perf_counter()
        for _ in range(steps):
            obs, *_ = vec.step(act(obs))
        today = steps * vec.num_envs / (time.perf_counter() - start)
        print(f"today's rollout (forward + VecEnv step): {today:,.0f} agent-steps/s")

        scenes = vec.scenes
        models = np.array([s.scene.model._address for s in scenes], np.int64)
        datas = np.array([s.scene.data._address for s in scenes], np.int64)
        substeps = scenes[0].config.substeps
        pool = ThreadPoolExecutor(1)
        halves = [list(range(k // 2)), list(range(k // 2, k))]
        spent = dict.fromkeys(("wait", "hand over", "conclude", "forward"), 0.0)

        def submit(idx, actions):
            for j, s in enumerate(idx):
                env = scenes[s]
                env.apply_actions(
                    env.check_action_array(actions[2 * j : 2 * j + 2].astype(np.float64))
                )
            return pool.submit(step_scenes, models[idx], datas[idx], substeps)

        def conclude(idx):
            out = []
            for s in idx:
                env = scenes[s]
                r = env.conclude(True)
                own = r.obs
                if r.terminated or r.truncated:
                    o, _ = env.reset()
                    own = np.stack([o[a] for a in env.possible_agents])
                out.append(slot_arrays(own, env.state()))
            return {key: np.concatenate([o[key] for o in out]) for key in out[0]}

        def timed(name, fn, *a):
            t0 = time.perf_counter()
            out = fn(*a)
            spent[name] += time.perf_counter() - t0
            return out

        obs = vec.reset()
        cut = 2 * len(halves[0])
        part = [{key: v[:cut] for key, v in obs.items()}, {key: v[cut:] for key, v in obs.items()}]
        start = time.perf_counter()
        jobs = [submit(halves[0], act(part[0])), None]
        pending = act(part[1])
        for _ in range(steps):
            for h in (0, 1):
                timed("wait", jobs[h].result)
                other = 1 - h
                jobs[other] = timed("hand over", submit, halves[other], pending)
                part[h] = timed("conclude", conclude, halves[h])
                pending = timed("forward", act, part[h])
        jobs[0].result()
        wall = time.perf_counter() - start
        rate = steps * vec.num_envs / wall
        print(
            f"half-batch rollout, physics overlapped: {rate:,.0f} agent-steps/s "
            f"({rate / today:.2f}x)"
        )
        split = ", ".join(f"{n} {1e3 * v / steps:.2f}" for n, v in spent.items())
        print(f"calling thread per step (ms): {split}; wall {1e3 * wall / steps:.2f}")
        start = time.perf_counter()
        for _ in range(200):
            step_scenes(models, datas, substeps)
        print(
            f"physics of all scenes, one thread: {5 * (time.perf_counter() - start):.2f} ms a step"
        )
        pool.shutdown()
        vec.close()


if __name__ == "__main__":
    main()

"""How far this machine's cores scale MuJoCo's physics alone, before any Python of ours.

The duplicated-agent scene (2 agents, no fingers) of a fresh synthetic dataset: K copies of
its model stepped from the same state, 4 substeps per control step, random PD targets. Prints
physics control steps/s of

- one thread stepping the K scenes one after another;
- a pool of 2 threads, each job one scene's whole run (coarse) or one control step of one
  scene (fine, as a VecEnv step would hand them out); ``mj_step`` releases the GIL;
- 2 processes at once, each stepping K scenes, against one such process alone.

    python benchmarks/core_scaling.py [--scenes 4] [--steps 300]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
from sb3_synagent.motion.synthetic import synthesize

SUBSTEPS = 4


def make_scenes(root: str, k: int):
    env = CoopManipulationEnv(
        EnvConfig(
            root,
            n_agents=2,
            hands="none",
            duplicate=True,
            action_mode="residual",
            random_start=False,
        )
    )
    env.reset(seed=0)
    model, data = env.scene.model, env.scene.data
    lo, hi = model.actuator_ctrlrange.T
    ctrl = np.random.default_rng(0).uniform(lo, hi, (k, model.nu))
    datas = []
    for i in range(k):
        d = mujoco.MjData(model)
        d.qpos[:], d.qvel[:], d.ctrl[:] = data.qpos, data.qvel, 0.5 * (lo + hi) + 0.1 * ctrl[i]
        datas.append(d)
    return model, datas


def serial(model, datas, steps: int) -> float:
    start = time.perf_counter()
    for _ in range(steps):
        for d in datas:
            mujoco.mj_step(model, d, nstep=SUBSTEPS)
    return len(datas) * steps / (time.perf_counter() - start)


def threaded(model, datas, steps: int, fine: bool) -> float:
    with ThreadPoolExecutor(2) as pool:
        start = time.perf_counter()
        if fine:
            for _ in range(steps):
                list(pool.map(lambda d: mujoco.mj_step(model, d, nstep=SUBSTEPS), datas))
        else:
            list(pool.map(lambda d: mujoco.mj_step(model, d, nstep=SUBSTEPS * steps), datas))
        return len(datas) * steps / (time.perf_counter() - start)


def _process(root: str, k: int, steps: int, barrier, out) -> None:
    model, datas = make_scenes(root, k)
    barrier.wait()
    out.put(serial(model, datas, steps))


def processes(root: str, k: int, steps: int, n: int) -> float:
    ctx = mp.get_context("spawn")
    barrier, out = ctx.Barrier(n), ctx.Queue()
    procs = [ctx.Process(target=_process, args=(root, k, steps, barrier, out)) for _ in range(n)]
    for p in procs:
        p.start()
    rates = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return float(sum(rates))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=4)
    parser.add_argument("--steps", type=int, default=300, help="control steps per scene")
    args = parser.parse_args()
    root = f"{tempfile.mkdtemp()}/bench"
    synthesize(root, seed=0, subjects=["agent"], solo_per_subject=2, pairs=0)
    model, datas = make_scenes(root, args.scenes)
    serial(model, datas, 20)  # warm-up
    base = serial(model, make_scenes(root, args.scenes)[1], args.steps)
    rows = [
        ("1 thread, scenes in turn", base),
        (
            "2 threads, a scene's whole run per job",
            threaded(model, make_scenes(root, args.scenes)[1], args.steps, fine=False),
        ),
        (
            "2 threads, one control step per job",
            threaded(model, make_scenes(root, args.scenes)[1], args.steps, fine=True),
        ),
        ("1 process (same work, spawned)", processes(root, args.scenes, args.steps, 1)),
        ("2 processes at once (sum)", processes(root, args.scenes, args.steps, 2)),
    ]
    print(
        f"{args.scenes} scenes x {args.steps} control steps x {SUBSTEPS} substeps, "
        f"{mp.cpu_count()} CPUs"
    )
    print(f"{'how':<42} {'control steps/s':>15} {'vs 1 thread':>11}")
    for label, rate in rows:
        print(f"{label:<42} {rate:>15.0f} {rate / base:>10.2f}x")


if __name__ == "__main__":
    main()

"""Agent-steps/s of the warp backend at K batched scenes, beside the CPU backend.

For each K of ``--sizes`` (default 4 64 1024 4096): the two-agent carry scene (synthetic pair
clips made for the agent's own body, no fingers, the long box), K scenes x 2 agents:

- env only, device: ``WarpScenes.step`` under random actions (physics, state read, contact
  forces, interaction graph, observations, rewards, terminations; nothing leaves the device);
- env only, VecEnv: ``WarpSelfPlayVecEnv.step`` (the above, plus the host copies, infos,
  episode bookkeeping and resets SB3 needs);
- MAPPO training: ``n_steps`` x K x 2 agent steps per PPO update (rollout + update), the
  policy on the same device, timed over ``--updates`` updates after one warm-up update.

The CPU backend (``SelfPlayVecEnv`` of 4 C MuJoCo scenes, its training with the same
settings) is measured once for comparison. A size that does not fit (out of memory) or would
run past ``--seconds`` per measurement is skipped, saying so.

    python benchmarks/gpu_throughput.py [--device cuda] [--sizes 4 64 1024 4096]
        [--updates 2] [--seconds 120]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch as th

PAIR = "SynAgent/PairImitation-v0"
HP = {
    "n_steps": 16,
    "n_epochs": 2,
    "learning_rate": 1e-4,
    "policy_kwargs": {"net_arch": {"pi": [256, 256], "vf": [256, 256]}, "log_std_init": -1.6},
}


def dataset(root: Path) -> dict:
    from sb3_synagent.motion.dataset import Dataset
    from sb3_synagent.motion.synthetic import synthesize

    ds = synthesize(root / "pairs", seed=0, subjects=["agent"], solo_per_subject=0, pairs=2,
                    pair_objects=["box_long"])  # fmt: skip
    clips = [e.name for e in Dataset.load(ds.root).clips]
    return {"dataset": str(ds.root), "clips": clips, "hands": "none", "random_start": True}


def timed(fn, steps: int, seconds: float) -> float | None:
    """Calls of ``fn`` per second over ``steps`` calls after one warm-up (None: the warm-up
    says ``steps`` calls would take longer than ``seconds``)."""
    start = time.perf_counter()
    fn()
    first = time.perf_counter() - start
    if first * steps > seconds:
        return None
    start = time.perf_counter()
    for _ in range(steps):
        fn()
    return steps / (time.perf_counter() - start)


def sync(device: str) -> None:
    if device.startswith("cuda"):
        th.cuda.synchronize()


def env_rates(env_kwargs: dict, k: int, device: str, seconds: float) -> tuple:
    from sb3_synagent.envs import make_scene
    from sb3_synagent.envs.warp_scenes import WarpScenes
    from sb3_synagent.wrappers.warp_vec import WarpSelfPlayVecEnv

    batch = WarpScenes(make_scene(PAIR, **env_kwargs), k, device)
    batch.reset()
    shape = (k, 2, batch.env.action_space("agent_0").shape[0])

    def device_step():
        step = batch.step(0.1 * th.randn(shape, device=batch.device))
        batch.reset(step.done)
        sync(device)

    core = timed(device_step, 20, seconds)
    vec = WarpSelfPlayVecEnv(lambda: make_scene(PAIR, **env_kwargs), k, device)
    vec.reset()
    acts = 0.1 * np.random.default_rng(0).standard_normal((k * 2, shape[2])).astype(np.float32)
    wrapped = timed(lambda: vec.step(acts), 20, seconds)
    vec.close()
    per = 2 * k
    return (None if core is None else core * per), (None if wrapped is None else wrapped * per)


def training_rate(env_kwargs: dict, k: int, backend: str, device: str, updates: int,
                  seconds: float) -> float | None:  # fmt: skip
    from sb3_synagent.algos import MAPPO
    from sb3_synagent.training.run import make_env

    env = make_env(PAIR, k, env_kwargs, 0, True, 0.99, backend, device)
    hp = {**HP, "batch_size": min(4096, HP["n_steps"] * k * 2)}
    model = MAPPO("CentralValuePolicy", env, seed=0, device=device, **hp)
    per_update = HP["n_steps"] * k * 2
    model.learn(per_update)  # warm-up: compiled kernels, first resets
    start = time.perf_counter()
    model.learn(per_update, reset_num_timesteps=False)
    one = time.perf_counter() - start
    if one * updates > seconds:
        env.close()
        return per_update / one
    start = time.perf_counter()
    model.learn(per_update * updates, reset_num_timesteps=False)
    rate = per_update * updates / (time.perf_counter() - start)
    env.close()
    return rate


def show(value: float | None, why: str = "skipped: past --seconds") -> str:
    return f"{value:12,.0f}" if value is not None else f"  {why}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--device", default="cuda" if th.cuda.is_available() else "cpu")
    p.add_argument("--sizes", type=int, nargs="+", default=[4, 64, 1024, 4096])
    p.add_argument("--updates", type=int, default=2)
    p.add_argument("--seconds", type=float, default=120.0)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        env_kwargs = dataset(Path(tmp))
        gpu = th.cuda.get_device_name() if args.device.startswith("cuda") else "Warp's CPU device"
        print(f"agent-steps/s, two-agent carry scenes, warp on {args.device} ({gpu})")
        cpu_train = training_rate(env_kwargs, 4, "mujoco", "cpu", args.updates, args.seconds)
        print(f"CPU backend (C MuJoCo, 4 scenes), MAPPO training: {show(cpu_train)}")
        print(f"{'K':>6} {'env (device)':>14} {'env (VecEnv)':>14} {'MAPPO training':>16}")
        for k in args.sizes:
            try:
                core, vec = env_rates(env_kwargs, k, args.device, args.seconds)
                update = None if vec is None else HP["n_steps"] * 2 * k / vec
                train = (
                    None
                    if update is None or 2 * update > args.seconds  # warm-up + one update
                    else training_rate(env_kwargs, k, "warp", args.device, args.updates,
                                       args.seconds)
                )  # fmt: skip
            except (RuntimeError, MemoryError) as exc:  # CUDA / Warp out of memory
                if "memory" not in str(exc).lower() and not isinstance(exc, MemoryError):
                    raise
                print(f"{k:>6}   skipped: does not fit ({str(exc).splitlines()[0][:80]})")
                continue
            print(f"{k:>6} {show(core):>14} {show(vec):>14} {show(train):>16}", flush=True)


if __name__ == "__main__":
    main()

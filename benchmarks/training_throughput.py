"""MAPPO training throughput on the 2-agent scene with each way of stepping the scenes.

Same scenes (duplicated-agent imitation, no fingers), same policy and hyperparameters, this
machine, one run each: the self-play VecEnv (a loop, and a 2-thread pool) against SB3's
``DummyVecEnv`` and ``SubprocVecEnv`` of the same scenes (through ``SlotsVecEnv``). For the
self-play loop it also splits wall time into physics (``mj_step``), observation + reward,
the rest of the environment step, policy inference (rollout time outside the environment)
and the PPO update.

    python benchmarks/training_throughput.py [--scenes 4] [--updates 3]
"""

from __future__ import annotations

import argparse
import functools
import tempfile
import time
import warnings

import torch
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from sb3_synagent.algos import MAPPO
from sb3_synagent.envs import CoopManipulationEnv, make_scene
from sb3_synagent.motion.synthetic import synthesize
from sb3_synagent.sim.scene import Scene
from sb3_synagent.wrappers import make_selfplay_env
from sb3_synagent.wrappers.scene_gym import SceneGymEnv, SlotsVecEnv

ENV = "SynAgent/DuoImitation-v0"
HP = {
    "n_steps": 256,
    "batch_size": 1024,
    "n_epochs": 5,
    "learning_rate": 1e-4,
    "policy_kwargs": {"net_arch": {"pi": [256, 256], "vf": [256, 256]}, "log_std_init": -1.6},
}


class Timer:
    """Wraps methods to add up the seconds spent in them."""

    def __init__(self):
        self.total: dict[str, float] = {}
        self._undo = []

    def wrap(self, owner, name: str, label: str) -> None:
        original = getattr(owner, name)
        self.total.setdefault(label, 0.0)

        @functools.wraps(original)
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.total[label] += time.perf_counter() - start

        setattr(owner, name, timed)
        self._undo.append((owner, name, original))

    def undo(self) -> None:
        for owner, name, original in reversed(self._undo):
            setattr(owner, name, original)
        self._undo.clear()


def _scene(root: str):
    return make_scene(ENV, dataset=root, action_mode="residual")


def make_vec(kind: str, root: str, k: int):
    if kind == "selfplay loop":
        return make_selfplay_env(ENV, k, {"dataset": root, "action_mode": "residual"}, 0)
    if kind == "selfplay 2 threads":
        return make_selfplay_env(ENV, k, {"dataset": root, "action_mode": "residual"}, 0, 2)
    fns = [functools.partial(SceneGymEnv, functools.partial(_scene, root))] * k
    vec = DummyVecEnv(fns) if kind == "DummyVecEnv" else SubprocVecEnv(fns, "spawn")
    vec = SlotsVecEnv(vec)
    vec.seed(0)
    return vec


def run(
    kind: str,
    root: str,
    k: int,
    updates: int,
    timer: Timer | None = None,
    torch_threads: int | None = None,
) -> float:
    default_threads = torch.get_num_threads()
    if torch_threads:
        torch.set_num_threads(torch_threads)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        vec = make_vec(kind, root, k)
    model = MAPPO("CentralValuePolicy", vec, seed=0, device="cpu", **HP)
    model.learn(model.n_steps * vec.num_envs)  # warm-up: compiled kernels, first resets
    if timer is not None:
        timer.wrap(Scene, "step", "physics")
        timer.wrap(CoopManipulationEnv, "evaluate", "observation + reward")
        timer.wrap(vec, "step_wait", "environment step")
        timer.wrap(model, "collect_rollouts", "rollout")
        timer.wrap(model, "train", "update")
    steps = updates * model.n_steps * vec.num_envs
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - start
    if timer is not None:
        timer.total["wall"] = wall
        timer.undo()
    vec.close()
    torch.set_num_threads(default_threads)
    return steps / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=4)
    parser.add_argument("--updates", type=int, default=3)
    args = parser.parse_args()
    root = f"{tempfile.mkdtemp()}/bench"
    synthesize(root, seed=0, subjects=["agent"], solo_per_subject=2, pairs=0)
    print(
        f"MAPPO, {args.scenes} scenes x 2 agents, {HP['n_steps']} steps per rollout, "
        f"{args.updates} updates"
    )
    print(f"{'stepping':<20} {'agent-steps/s':>14}")
    timer = Timer()
    base = None
    print(f"(torch uses {torch.get_num_threads()} threads unless said)")
    for kind in ("selfplay loop", "selfplay 2 threads", "DummyVecEnv", "SubprocVecEnv"):
        rate = run(
            kind, root, args.scenes, args.updates, timer if kind == "selfplay loop" else None
        )
        base = base or rate
        print(f"{kind:<20} {rate:>14.0f}   ({rate / base:.2f}x the loop)")
    rate = run("selfplay loop", root, args.scenes, args.updates, torch_threads=1)
    print(f"{'loop, torch 1 thread':<20} {rate:>14.0f}   ({rate / base:.2f}x the loop)")
    t = timer.total
    parts = {
        "physics (mj_step)": t["physics"],
        "observation + reward": t["observation + reward"],
        "rest of env step": t["environment step"] - t["physics"] - t["observation + reward"],
        "policy inference + buffer": t["rollout"] - t["environment step"],
        "PPO update": t["update"],
    }
    print("\nwhere the self-play loop's wall time goes")
    for name, secs in parts.items():
        print(f"  {name:<26} {100 * secs / t['wall']:5.1f} %")


if __name__ == "__main__":
    main()

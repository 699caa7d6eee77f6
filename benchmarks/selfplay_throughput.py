"""Agent-steps per second of the self-play VecEnv, scenes stepped in a loop or on threads.

2-agent scenes (duplicated-agent imitation), random residual actions, resets included.

    python benchmarks/selfplay_throughput.py [--scenes 2 4] [--steps 600] [--hands none]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings

import numpy as np

from sb3_synagent.motion.synthetic import synthesize
from sb3_synagent.wrappers import make_selfplay_env


def rate(vec, steps: int) -> float:
    vec.seed(0)
    vec.reset()
    rng = np.random.default_rng(0)
    shape = (vec.num_envs,) + vec.action_space.shape
    for _ in range(20):  # warm-up (first resets, compiled kernels)
        vec.step((0.2 * rng.uniform(-1, 1, shape)).astype(np.float32))
    start = time.perf_counter()
    for _ in range(steps):
        vec.step((0.2 * rng.uniform(-1, 1, shape)).astype(np.float32))
    return steps * vec.num_envs / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, nargs="+", default=[2, 4])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--hands", default="none")
    args = parser.parse_args()
    root = f"{tempfile.mkdtemp()}/bench"
    synthesize(root, seed=0, subjects=["agent"], solo_per_subject=2, pairs=0)
    print(
        f"{'scenes':>6} {'slots':>5} {'loop agent-steps/s':>19} {'threads agent-steps/s':>22} "
        f"{'speed-up':>8}"
    )
    for k in args.scenes:
        figures = []
        for threads in (0, 2):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                vec = make_selfplay_env(
                    "SynAgent/DuoImitation-v0",
                    k,
                    {"dataset": root, "hands": args.hands, "action_mode": "residual"},
                    threads=threads,
                )
            figures.append(rate(vec, args.steps))
            vec.close()
        print(
            f"{k:>6} {2 * k:>5} {figures[0]:>19.0f} {figures[1]:>22.0f} "
            f"{figures[1] / figures[0]:>8.2f}"
        )


if __name__ == "__main__":
    main()

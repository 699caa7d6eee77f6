"""DAgger-PPO's cost of its teachers: agent-steps/s with N = 2 and N = 8 teachers against plain
MAPPO on the same scenes, policy and PPO settings (``training_throughput.py``'s), in one run.

Teachers are frozen policies of the student's architecture ([256, 256] actor) with random
weights: what they answer does not change their cost, and every sample is labelled whoever
acts. The tiny carry-free synthetic clips are split round-robin between the teachers, so each
teacher runs once per step on the slots routed to it (issue 13's goal: at most 25 % extra at
N = 8). Each measurement is a fresh model after a one-rollout warm-up, alternating.

    python benchmarks/dagger_throughput.py [--runs 2] [--updates 3] [--teachers 2 8]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings

import numpy as np
from training_throughput import ENV, HP, SCENES


def measure(root: str, teachers: int, updates: int) -> float:
    from sb3_synagent.algos import MAPPO, DAggerPPO
    from sb3_synagent.policies import CentralValuePolicy
    from sb3_synagent.policies.frozen import FrozenPolicy
    from sb3_synagent.policies.teachers import TeacherBank
    from sb3_synagent.wrappers import make_selfplay_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        vec = make_selfplay_env(ENV, SCENES, {"dataset": root, "action_mode": "residual"}, 0)
    if teachers == 0:
        model = MAPPO("CentralValuePolicy", vec, seed=0, device="cpu", **HP)
    else:
        clips = vec.get_attr("clip_names")[0]
        arch = HP["policy_kwargs"]["net_arch"]
        bank = TeacherBank(
            {
                f"t{i}": FrozenPolicy(
                    CentralValuePolicy(
                        vec.observation_space, vec.action_space, lambda _: 0.0, net_arch=arch
                    )
                )
                for i in range(teachers)
            },
            {f"t{i}": clips[i::teachers] for i in range(teachers) if clips[i::teachers]},
        )
        model = DAggerPPO(
            "CentralValuePolicy", vec, teachers=bank, kappa=0, eps=2, seed=0, device="cpu", **HP
        )
    model.learn(model.n_steps * vec.num_envs)
    steps = updates * model.n_steps * vec.num_envs
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - start)
    vec.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--updates", type=int, default=3)
    parser.add_argument("--teachers", type=int, nargs="+", default=[2, 8])
    args = parser.parse_args()
    from sb3_synagent.motion.synthetic import synthesize

    with tempfile.TemporaryDirectory() as tmp:
        root = f"{tmp}/bench"
        synthesize(root, seed=0, subjects=["agent"], solo_per_subject=8, pairs=0)
        kinds = [0, *args.teachers]
        rates: dict[int, list[float]] = {k: [] for k in kinds}
        print("| run | algorithm | agent-steps/s |\n|---|---|---|")
        for run in range(1, args.runs + 1):
            for k in kinds:
                rates[k].append(measure(root, k, args.updates))
                name = "MAPPO" if k == 0 else f"DAgger-PPO, {k} teachers"
                print(f"| {run} | {name} | {rates[k][-1]:,.0f} |", flush=True)
        base = float(np.mean(rates[0]))
        for k in args.teachers:
            mean = float(np.mean(rates[k]))
            print(
                f"{k} teachers: {mean:,.0f} agent-steps/s, {100 * (base / mean - 1):.1f} % "
                f"more time per step than MAPPO ({base:,.0f})"
            )


if __name__ == "__main__":
    main()

"""DAgger-PPO's cost of its teachers: agent-steps/s with N = 2 and N = 8 teachers against plain
MAPPO on the same scenes, policy and PPO settings (``training_throughput.py``'s), in one run.

Teachers are frozen copies of the student's initial weights ([256, 256] actor): what they
answer does not change their cost, and the student then stays where MAPPO's starts, so both
runs meet the same episodes (random teachers acting or pulling the student off would end
episodes sooner, and resets cost more than steps). The teachers never act (beta = 0): every
sample is still labelled, which is the cost measured. The agent's own synthetic clips (the
generator plays 5) are split round-robin between the teachers, so each teacher runs once per
step on the slots routed to it: with 4 scenes at most 4 teachers run in a step, whether the
bank holds 5 or 8 (issue 13's
goal: at most 25 % extra at N = 8). Each measurement is a fresh model after a one-rollout
warm-up, alternating.

    python benchmarks/dagger_throughput.py [--runs 2] [--updates 3] [--teachers 2 8]
"""

from __future__ import annotations

import argparse
import tempfile
import warnings

import numpy as np
from training_throughput import ENV, HP, SCENES, time_updates


def measure(root: str, teachers: int, updates: int) -> float:
    from sb3_synagent.algos import MAPPO, DAggerPPO
    from sb3_synagent.policies import CentralValuePolicy
    from sb3_synagent.policies.frozen import PolicyActor
    from sb3_synagent.policies.teachers import TeacherBank
    from sb3_synagent.wrappers import make_selfplay_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        vec = make_selfplay_env(ENV, SCENES, {"dataset": root, "action_mode": "residual"}, 0)
    if teachers == 0:
        model = MAPPO("CentralValuePolicy", vec, seed=0, device="cpu", **HP)
    else:
        clips = vec.get_attr("clip_names")[0]
        model = DAggerPPO("CentralValuePolicy", vec, kappa=-1, eps=1, seed=0, device="cpu", **HP)
        kwargs = dict(HP["policy_kwargs"])
        frozen = {}
        for i in range(teachers):
            copy = CentralValuePolicy(
                vec.observation_space, vec.action_space, lambda _: 0.0, **kwargs
            )
            copy.load_state_dict(model.policy.state_dict())
            frozen[f"t{i}"] = PolicyActor(copy)
        groups = {f"t{i}": clips[i::teachers] for i in range(teachers) if clips[i::teachers]}
        model.teachers = TeacherBank(frozen, groups)
    return time_updates(model, vec, updates)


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

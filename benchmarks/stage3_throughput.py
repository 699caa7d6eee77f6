"""Stage III's training cost: agent-steps/s of the cVAE student by DAgger-PPO (a teacher bank
labelling every slot from the imitation observation group) against MAPPO with the Stage I
policy on the same scene, in one run.

The scene is ``SynAgent/PairTrajectory-v0`` on the agent's own synthetic two-person clips
(4 scenes x 2 agents, no fingers, absolute targets, the teacher and condition groups on for
both), ``training_throughput.py``'s PPO settings. MAPPO: ``CentralValuePolicy`` [256, 256] on
``"obs"``. Stage III: ``CVAEPolicy`` (latent 32, encoder [256, 256], decoder [256, 256]) and
one frozen teacher of the imitation observation ([256, 256], random weights: what it answers
does not change its cost) that never acts (beta 0), so both runs meet the same kind of
episodes. Each measurement is a fresh model after a one-rollout warm-up, alternating.

    python benchmarks/stage3_throughput.py [--runs 2] [--updates 3]
"""

from __future__ import annotations

import argparse
import tempfile
import warnings

import numpy as np
from training_throughput import HP, SCENES, time_updates

TRAJ = "SynAgent/PairTrajectory-v0"
ENV_KW = {
    "hands": "none",
    "action_mode": "absolute",
    "absolute_scale": 0.25,
    "teacher_obs_terms": "imitation",
    "condition_terms": ["trajectory"],
}


def measure(root: str, stage3: bool, updates: int) -> float:
    from sb3_synagent.algos import MAPPO, DAggerPPO
    from sb3_synagent.pipeline.stage3 import teacher_slot_space
    from sb3_synagent.policies import CentralValuePolicy
    from sb3_synagent.policies.frozen import PolicyActor
    from sb3_synagent.policies.teachers import TeacherBank
    from sb3_synagent.wrappers import make_selfplay_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        vec = make_selfplay_env(TRAJ, SCENES, {"dataset": root, **ENV_KW}, 0)
    net = HP["policy_kwargs"]
    if not stage3:
        model = MAPPO("CentralValuePolicy", vec, seed=0, device="cpu", **HP)
    else:
        space = teacher_slot_space(vec.observation_space, 2)
        teacher = PolicyActor(CentralValuePolicy(space, vec.action_space, lambda _: 0.0, **net))
        clips = list(vec.get_attr("clip_names")[0])
        hp = {**HP, "policy_kwargs": {**net, "latent_dim": 32, "encoder_arch": [256, 256]}}
        model = DAggerPPO(
            "CVAEPolicy", vec, teachers=TeacherBank({"t": teacher}, {"t": clips}), kappa=-1,
            eps=1, surrogate="student", seed=0, device="cpu", **hp,
        )  # fmt: skip
    return time_updates(model, vec, updates)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--updates", type=int, default=3)
    args = parser.parse_args()
    from sb3_synagent.motion.synthetic import synthesize

    with tempfile.TemporaryDirectory() as tmp:
        root = f"{tmp}/bench"
        synthesize(root, seed=1, subjects=["agent"], solo_per_subject=0, pairs=2)
        rates: dict[bool, list[float]] = {False: [], True: []}
        print("| run | algorithm | agent-steps/s |\n|---|---|---|")
        for run in range(1, args.runs + 1):
            for stage3 in (False, True):
                rates[stage3].append(measure(root, stage3, args.updates))
                name = "DAgger-PPO, cVAE student, 1 teacher" if stage3 else "MAPPO (Stage I)"
                print(f"| {run} | {name} | {rates[stage3][-1]:,.0f} |", flush=True)
        base, s3 = float(np.mean(rates[False])), float(np.mean(rates[True]))
        print(
            f"Stage III {s3:,.0f} agent-steps/s against MAPPO {base:,.0f}: "
            f"{100 * (base / s3 - 1):.1f} % more time per step"
        )


if __name__ == "__main__":
    main()

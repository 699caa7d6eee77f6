"""Environment throughput against bare physics, 2-agent scene, with and without fingers.

Prints physics-only control steps/s (``mj_step`` x substeps with random targets), environment
steps/s (``CoopManipulationEnv.step`` with random actions, resets included) and the cost of
everything the environment adds (observation, reward, termination, contacts, state reads and
bookkeeping) as a fraction of the physics time.

    python benchmarks/env_throughput.py [--steps 3000] [--dataset DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings

import mujoco
import numpy as np

from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
from sb3_synagent.motion.synthetic import synthesize


def physics_only(env: CoopManipulationEnv, steps: int, rng: np.random.Generator) -> float:
    """Control steps per second of the bare physics of ``env``'s scene."""
    env.reset(seed=0, options={"start": 0})
    m, d = env.scene.model, env.scene.data
    lo, hi = m.actuator_ctrlrange.T
    substeps = env.config.substeps
    start = time.perf_counter()
    for i in range(steps):
        if i % 200 == 0:  # stay in plausible states, as the environment's resets do
            env.set_reference_state(0)
        d.ctrl[:] = rng.uniform(lo, hi)
        for _ in range(substeps):
            mujoco.mj_step(m, d)
    return steps / (time.perf_counter() - start)


def env_steps(
    env: CoopManipulationEnv, steps: int, rng: np.random.Generator, noise: float
) -> tuple[float, float]:
    """Environment steps per second, and the share of that time spent outside ``mj_step``
    relative to the time inside it (observation, reward, termination, contacts, state reads,
    resets, bookkeeping), measured on the same states.

    Actions are residuals of size ``noise`` around the reference: episodes of realistic
    length (uniformly random targets make the agents fall within a few steps, and then
    resets dominate)."""
    for clip in env.clip_names:  # build every scene and reference before timing
        env.reset(options={"clip": clip})
    env.reset(seed=0)
    n = env.action_space("agent_0").shape[0]
    scenes = list(env.library.scenes.values())
    inside = -sum(s.physics_seconds for s in scenes)
    start = time.perf_counter()
    for _ in range(steps):
        if not env.agents:
            env.reset()
        env.step({a: (noise * rng.uniform(-1, 1, n)).astype(np.float32) for a in env.agents})
    total = time.perf_counter() - start
    inside += sum(s.physics_seconds for s in scenes)
    return steps / total, (total - inside) / inside


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--dataset", default=None, help="default: a fresh synthetic one")
    parser.add_argument(
        "--noise",
        type=float,
        default=0.2,
        help="size of the random residual actions (1 = full residual range)",
    )
    args = parser.parse_args()
    root = args.dataset or f"{tempfile.mkdtemp()}/bench"
    if args.dataset is None:
        synthesize(root, seed=0, subjects=["agent"], solo_per_subject=2, pairs=1)
    print(
        f"{'scene':<34} {'physics steps/s':>15} {'env steps/s':>11} {'env/physics':>11} "
        f"{'non-physics / physics':>22}"
    )
    for hands in ("none", "full"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env = CoopManipulationEnv(
                EnvConfig(root, n_agents=2, hands=hands, duplicate=True, action_mode="residual")
            )
        rng = np.random.default_rng(0)
        phys = np.median([physics_only(env, args.steps, rng) for _ in range(3)])
        runs = [env_steps(env, args.steps, rng, args.noise) for _ in range(3)]
        full = float(np.median([r[0] for r in runs]))
        share = float(np.median([r[1] for r in runs]))
        label = f"2 agents, hands={hands} ({len(env.scene.agents[0].body_ids)} bodies)"
        print(f"{label:<34} {phys:>15.0f} {full:>11.0f} {full / phys:>11.2f} {share:>22.0%}")


if __name__ == "__main__":
    main()

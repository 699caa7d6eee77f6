"""Physics settings compared in training states: cost, solver work, stability and tracking.

Each variant (time step x substeps at 30 Hz control, and MuJoCo options) is measured on the
states a trained policy visits: the shipped tiny Stage I duo model (``pretrained:stage1-tiny``)
acts on the tiny carry clips, episodes from random frames, resets included, so the agents
track, stand and hold as in training (bare-physics loops from reset poses make fewer contacts
and run 2-3x faster). Per variant it prints:

- physics control steps/s (``mj_step`` x substeps only, the scene's own timer) and its share of
  the whole environment step;
- mean solver iterations and contacts per physics step;
- the policy's mean episode length and completed carries from frame 0 (the model was trained
  at this release's physics: a drop says a setting changes what a policy meets, not that it
  is unusable);
- stability: uniformly random absolute targets for ``--random-steps`` control steps, resets
  every 200 steps, counting simulator blow-ups (MuJoCo's own warnings).

    python benchmarks/physics_settings.py [--steps 1500] [--random-steps 3000]
        [--variants 90x3 120x4-0.2.0 ...]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import mujoco
import numpy as np

from sb3_synagent.body.humanoid import set_armature
from sb3_synagent.envs import make_scene
from sb3_synagent.eval.imitation import eval_kwargs, evaluate
from sb3_synagent.motion.excerpt import excerpt_dataset
from sb3_synagent.motion.synthetic import synthesize
from sb3_synagent.sim.scene import LEGACY_PHYSICS
from sb3_synagent.training.runs import RunInfo, actor_from_run

MODEL = "pretrained:stage1-tiny"
#: name -> (substeps at 30 Hz, MuJoCo option overrides of this release's physics; the key
#: ``armature_min`` raises every hinge's armature to at least that, kg m^2, and
#: ``armature_0.2`` puts back 0.2.0's, 0.02 but on wrists and fingers). This release: ``90x3``
#: (1/90 s x 3, implicitfast, armature 0.05); 0.2.0 simulated ``120x4-0.2.0``.
VARIANTS: dict[str, tuple[int, dict]] = {
    "90x3": (3, {}),
    "120x4-0.2.0": (4, {"armature_0.2": True}),
    "90x3-armature0.02": (3, {"armature_0.2": True}),
    "60x2": (2, {}),
    "60x2-armature0.1": (2, {"armature_min": 0.1}),
    "60x2-implicit": (2, {"integrator": mujoco.mjtIntegrator.mjINT_IMPLICIT}),
    "90x3-pyramidal": (3, {"cone": mujoco.mjtCone.mjCONE_PYRAMIDAL}),
    "90x3-tol1e-6": (3, {"tolerance": 1e-6}),
    "90x3-iter10": (3, {"iterations": 10, "ls_iterations": 10}),
    "90x3-pgs": (3, {"solver": mujoco.mjtSolver.mjSOL_PGS}),
    "90x3-cg": (3, {"solver": mujoco.mjtSolver.mjSOL_CG}),
}


def carry_clips(root: Path) -> Path:
    """The README's tiny carry excerpts (the clips the shipped model was trained on)."""
    full = synthesize(
        root / "full",
        seed=0,
        subjects=["agent"],
        solo_objects=["woodchair", "suitcase", "monitor"],
        solo_per_subject=3,
        pairs=0,
    )
    return excerpt_dataset(full.root, root / "carry", 2.0, lead=-1.5)[0].root


def scene(model: str, dataset: Path, substeps: int, options: dict, **extra):
    """The duo scene with every clip's MuJoCo model built and ``options`` applied to it."""
    info = RunInfo.read(model)
    kwargs = {**info.env_kwargs, "dataset": str(dataset), "substeps": substeps, **extra}
    env = make_scene(info.env_id, **kwargs)
    for name in env.clip_names:
        env.reset(options={"clip": name})
    for sc in env.library.scenes.values():
        for key, value in options.items():
            if key == "armature_0.2":
                set_armature(sc.model, LEGACY_PHYSICS["armature"])
            elif key == "armature_min":  # every humanoid hinge at least this armature
                hinges = sc.model.jnt_dofadr[sc.model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE]
                sc.model.dof_armature[hinges] = np.maximum(sc.model.dof_armature[hinges], value)
            else:
                setattr(sc.model.opt, key, value)
    return env


def training_states(model: str, env, steps: int, seed: int) -> dict:
    """The policy acting from random frames for ``steps`` control steps."""
    actor = actor_from_run(model, env)
    obs, _ = env.reset(seed=seed)
    for sc in env.library.scenes.values():
        sc.physics_seconds = 0.0
    iters = contacts = n = 0
    start = time.perf_counter()
    for _ in range(steps):
        obs, *_ = env.step(actor(env, obs))
        d = env.scene.data
        iters += int(d.solver_niter[0])
        contacts += int(d.ncon)
        n += 1
        if not env.agents:
            obs, _ = env.reset()
    wall = time.perf_counter() - start
    physics = sum(sc.physics_seconds for sc in env.library.scenes.values())
    return {
        "physics_steps_s": steps / physics,
        "env_steps_s": steps / wall,
        "physics_share": physics / wall,
        "iterations": iters / n,
        "contacts": contacts / n,
    }


def tracking(model: str, env) -> tuple[float, int]:
    """Mean episode length and completed carries of the policy from frame 0."""
    episodes = evaluate(env, actor_from_run(model, env))
    return float(np.mean([e.length for e in episodes])), sum(e.success for e in episodes)


def random_stability(
    model: str, dataset: Path, substeps: int, options: dict, steps: int, seed: int
) -> int:
    """Blow-ups under uniformly random absolute targets (resets every 200 steps)."""
    env = scene(
        model,
        dataset,
        substeps,
        options,
        action_mode="absolute",
        termination={
            "body_error": 1e9,
            "object_error": 1e9,
            "root_height": -1e9,
            "hand_mismatch_frames": 10**9,
        },
    )
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    blowups = 0
    for t in range(steps):
        acts = {a: rng.uniform(-1, 1, env.action_space(a).shape) for a in env.possible_agents}
        _, _, _, _, infos = env.step(acts)
        if not env.agents:
            blowups += int(next(iter(infos.values())).get("unstable", False))
            env.reset()
        elif t % 200 == 199:
            env.reset()
    return blowups


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--random-steps", type=int, default=3000)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--model", default=MODEL, help="the duo policy acting (a run folder)")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as tmp:
        dataset = carry_clips(Path(tmp))
        print(
            "| variant | physics control steps/s | env steps/s | physics share | solver "
            "iterations | contacts | policy ep. len. | carries done | blow-ups |"
        )
        print("|---|---|---|---|---|---|---|---|---|")
        for name in args.variants:
            substeps, options = VARIANTS[name]
            env = scene(args.model, dataset, substeps, options)
            s = training_states(args.model, env, args.steps, args.seed)
            env.close()
            env = scene(args.model, dataset, substeps, options, **eval_kwargs({}))
            length, done = tracking(args.model, env)
            env.close()
            blowups = random_stability(
                args.model, dataset, substeps, options, args.random_steps, args.seed
            )
            print(
                f"| {name} | {s['physics_steps_s']:,.0f} | {s['env_steps_s']:,.0f} | "
                f"{100 * s['physics_share']:.1f} % | {s['iterations']:.2f} | "
                f"{s['contacts']:.1f} | {length:.1f} | {done} of 3 | {blowups} |",
                flush=True,
            )


if __name__ == "__main__":
    main()

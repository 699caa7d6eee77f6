"""The stability test of ``tests/body/test_humanoid.py`` at other physics settings.

One humanoid on the floor, 3,000 control steps at 30 Hz of uniformly random PD targets, no
resets, in the test's four variants (with and without fingers, the template and an extreme
shape); prints, per setting, which variants blew up (MuJoCo's bad-QACC warning).

    python benchmarks/humanoid_stability.py [--steps 3000]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import mujoco
import numpy as np

from sb3_synagent.body import HumanoidConfig, humanoid_model_xml
from sb3_synagent.body.humanoid import set_armature
from sb3_synagent.sim.scene import LEGACY_PHYSICS

VARIANTS = [
    ("none", None),
    ("full", None),
    ("none", (2.5, 1, 0, 0, 0.5, 0, -0.5, 0, 1, 0)),
    ("full", (-2.5, -0.5, 0, -0.5, 1, 1, 1, -0.5, -1, 0.5)),
]


def armature(value: float) -> Callable[[mujoco.MjModel], None]:
    def apply(m: mujoco.MjModel) -> None:
        hinges = m.jnt_dofadr[m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE]
        m.dof_armature[hinges] = np.maximum(m.dof_armature[hinges], value)

    return apply


def option(name: str, value) -> Callable[[mujoco.MjModel], None]:
    return lambda m: setattr(m.opt, name, value)


def contact_timeconst(value: float) -> Callable[[mujoco.MjModel], None]:
    def apply(m: mujoco.MjModel) -> None:
        m.geom_solref[:, 0] = value

    return apply


def gains(m: mujoco.MjModel, factor: float) -> None:
    """Every position actuator's stiffness times ``factor`` (a diagnosis, not a setting)."""
    m.actuator_gainprm[:, 0] *= factor
    m.actuator_biasprm[:, 1] *= factor


def armature_0_2(m: mujoco.MjModel) -> None:
    """0.2.0's armature: 0.02, 0.05 on wrists and fingers."""
    set_armature(m, LEGACY_PHYSICS["armature"])


#: name -> (substeps at 30 Hz, model tweak over this release's options: implicitfast,
#: armature 0.05 on every hinge)
SETTINGS: dict[str, tuple[int, Callable[[mujoco.MjModel], None]]] = {
    "1/90 s x 3 (this release)": (3, lambda m: None),
    "1/120 s x 4, armature 0.02 (0.2.0)": (4, armature_0_2),
    "1/90 s x 3, armature 0.02": (3, armature_0_2),
    "1/60 s x 2": (2, lambda m: None),
    "1/60 s x 2, armature >= 0.1": (2, armature(0.1)),
    "1/60 s x 2, contact time constant 0.04 s": (2, contact_timeconst(0.04)),
    "1/60 s x 2, 100 iterations": (2, option("iterations", 100)),
    "1/60 s x 2, impratio 1": (2, option("impratio", 1.0)),
    "1/60 s x 2, kp x 0.5": (2, lambda m: gains(m, 0.5)),
    "1/60 s x 2, implicit integrator": (
        2,
        option("integrator", mujoco.mjtIntegrator.mjINT_IMPLICIT),
    ),
}


def blows_up(hands: str, shape, substeps: int, tweak, steps: int, seed: int = 0) -> bool:
    xml = humanoid_model_xml(HumanoidConfig(hands, shape), timestep=1.0 / (30 * substeps))
    m = mujoco.MjModel.from_xml_string(xml)
    tweak(m)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(seed)
    lo, hi = m.actuator_ctrlrange.T
    for _ in range(steps):
        d.ctrl[:] = rng.uniform(lo, hi)
        for _ in range(substeps):
            mujoco.mj_step(m, d)
    return d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    parser.add_argument("--seed", type=int, default=0, help="of the random targets (the test: 0)")
    args = parser.parse_args()
    print("| setting | variants that blow up |\n|---|---|")
    for name in args.settings:
        substeps, tweak = SETTINGS[name]
        bad = [
            f"{h}{'' if s is None else ' + shape'}"
            for h, s in VARIANTS
            if blows_up(h, s, substeps, tweak, args.steps, args.seed)
        ]
        print(
            f"| {name} | {len(bad)} of {len(VARIANTS)}{': ' if bad else ''}{', '.join(bad)} |",
            flush=True,
        )


if __name__ == "__main__":
    main()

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


def fast(tweak: Callable[[mujoco.MjModel], None] | None = None):
    """``implicitfast`` (0.2.0's integrator), then ``tweak``."""

    def apply(m: mujoco.MjModel) -> None:
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        if tweak is not None:
            tweak(m)

    return apply


#: name -> (substeps at 30 Hz, model tweak over this release's options)
SETTINGS: dict[str, tuple[int, Callable[[mujoco.MjModel], None]]] = {
    "1/60 s x 2, implicit (this release)": (2, lambda m: None),
    "1/120 s x 4, implicitfast (0.2.0)": (4, fast()),
    "1/60 s x 2, implicitfast": (2, fast()),
    "1/60 s x 2, implicitfast, armature >= 0.05": (2, fast(armature(0.05))),
    "1/60 s x 2, implicitfast, armature >= 0.1": (2, fast(armature(0.1))),
    "1/60 s x 2, implicitfast, contact time constant 0.04 s": (2, fast(contact_timeconst(0.04))),
    "1/60 s x 2, implicitfast, 100 iterations": (2, fast(option("iterations", 100))),
    "1/60 s x 2, implicitfast, impratio 1": (2, fast(option("impratio", 1.0))),
    "1/60 s x 2, implicitfast, kp x 0.5": (2, fast(lambda m: gains(m, 0.5))),
    "1/90 s x 3, implicitfast, armature >= 0.05": (3, fast(armature(0.05))),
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

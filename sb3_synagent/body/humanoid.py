"""Parametric MJCF humanoid: SMPL-X topology, 3 hinges per joint, PD inside MuJoCo.

Every non-root joint is three hinges driven by MuJoCo ``position`` actuators (stiffness ``kp``)
with the matching damping on the joint itself, so the PD loop runs inside the physics step and
``implicitfast`` integrates the damping implicitly. The gains, armature and time step were chosen
so that uniformly random targets never destabilise the model (see ``tests/body``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sb3_synagent.body.geoms import DENSITY, body_geoms
from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.body.shape import ANKLE_HEIGHT, girth_scale, offsets_for_shape
from sb3_synagent.body.skeleton import (
    BODY_NAMES,
    GAIN_GROUPS,
    HINGE_AXES,
    HandsMode,
    gain_group,
    joint_range_deg,
)

#: Armature (reflected rotor inertia, kg m^2) per gain group: 0.05 on every hinge keeps the PD
#: loops stable at the 1/90 s step (0.2.0 had 0.02 on legs, toes, spine and arms at 1/120 s;
#: with it 1/90 s and 1/60 s blew up, see ``benchmarks/humanoid_stability.py``).
ARMATURE: dict[str, float] = {
    "leg": 0.05,
    "toe": 0.05,
    "spine": 0.05,
    "arm": 0.05,
    "wrist": 0.05,
    "finger": 0.05,
}


@dataclass(frozen=True)
class HumanoidConfig:
    """What makes one humanoid.

    :param hands: ``"full"`` (52 bodies, 153 actuated hinges) or ``"none"`` (22 bodies, 63)
    :param shape: ``(10,)`` shape vector (see :mod:`sb3_synagent.body.shape`); ``None`` = template
    :param prefix: prepended to every name, so several humanoids can share one scene
    :param gain_scale: factor on every stiffness and damping
    :param contype: MuJoCo collision type bits of the humanoid's geoms (default 2 with
        affinity 1: touches the floor and objects, never itself)
    :param conaffinity: MuJoCo collision affinity bits of the humanoid's geoms
    :param rgba: colour of the geoms
    """

    hands: HandsMode = "none"
    shape: tuple[float, ...] | None = None
    prefix: str = ""
    gain_scale: float = 1.0
    contype: int = 2
    conaffinity: int = 1
    rgba: tuple[float, float, float, float] = (0.55, 0.65, 0.85, 1.0)
    friction: tuple[float, float, float] = (1.0, 0.02, 0.01)

    def skeleton(self) -> Skeleton:
        return Skeleton.from_shape(None if self.shape is None else np.array(self.shape), self.hands)


@dataclass
class HumanoidParts:
    """The pieces a scene needs: the root body element and the actuator elements."""

    root: ET.Element
    actuators: list[ET.Element]
    skeleton: Skeleton
    joint_names: list[str] = field(default_factory=list)


def _fmt(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in np.atleast_1d(values))


def standing_height(skeleton: Skeleton) -> float:
    """Root height with straight legs and flat feet."""
    tpose = skeleton.tpose_positions()
    ankle = tpose[skeleton.index("L_Ankle")]
    return float(-ankle[2] + ANKLE_HEIGHT)


def build_humanoid(config: HumanoidConfig) -> HumanoidParts:
    """Build the body tree and actuators of one humanoid (not yet in a scene)."""
    skel = config.skeleton()
    offsets = dict(zip(BODY_NAMES, offsets_for_shape(skel.shape)))
    g = girth_scale(skel.shape)
    hand_geoms = config.hands == "full"
    p = config.prefix
    elements: dict[str, ET.Element] = {}
    actuators: list[ET.Element] = []
    joint_names: list[str] = []
    for i, name in enumerate(skel.names):
        parent = None if skel.parents[i] < 0 else elements[skel.names[skel.parents[i]]]
        pos = (0.0, 0.0, standing_height(skel) + 0.01) if parent is None else offsets[name]
        attrs = {"name": p + name, "pos": _fmt(pos)}
        body = ET.Element("body", attrs) if parent is None else ET.SubElement(parent, "body", attrs)
        elements[name] = body
        if parent is None:
            ET.SubElement(body, "freejoint", {"name": p + name})
        else:
            group = gain_group(name)
            kp, kv = (config.gain_scale * v for v in GAIN_GROUPS[group])
            rng = np.deg2rad(joint_range_deg(name))
            for k, axis in enumerate(HINGE_AXES):
                jname = f"{p}{name}_{axis}"
                joint_names.append(jname)
                ET.SubElement(
                    body,
                    "joint",
                    {
                        "name": jname,
                        "type": "hinge",
                        "pos": "0 0 0",
                        "axis": _fmt(np.eye(3)[k]),
                        "range": _fmt(rng[k]),
                        "limited": "true",
                        "damping": _fmt(kv),
                        "armature": _fmt(ARMATURE[group]),
                    },
                )
                actuators.append(
                    ET.Element(
                        "position",
                        {
                            "name": jname,
                            "joint": jname,
                            "kp": _fmt(kp),
                            "ctrlrange": _fmt(rng[k]),
                            "ctrllimited": "true",
                        },
                    )
                )
        for j, geom in enumerate(body_geoms(name, offsets, g, hand_geoms)):
            gattrs = {
                "name": f"{p}{name}_geom{j}",
                "type": geom.kind,
                "size": _fmt(geom.size),
                "density": _fmt(DENSITY),
                "contype": str(config.contype),
                "conaffinity": str(config.conaffinity),
                "rgba": _fmt(config.rgba),
                "friction": _fmt(config.friction),
                "condim": "3",
            }
            if geom.fromto is not None:
                gattrs["fromto"] = _fmt(geom.fromto)
            else:
                gattrs["pos"] = _fmt(geom.pos)
            ET.SubElement(body, "geom", gattrs)
    return HumanoidParts(elements[skel.names[0]], actuators, skel, joint_names)


#: The physics step, seconds: 1/90 s, three steps per 30 Hz control step. Settled in issue 12
#: (docs/results/log/physics_settings.md): 1/60 s (InterMimic's rate) blew the humanoid up under
#: ``implicitfast`` whatever the armature, solver or contact settings, and MuJoCo's full
#: ``implicit`` integrator, which fixed that, cost nearly all the gain (its velocity
#: derivatives of a 144-dof scene) and let carried objects slip out of the hands: a tiny
#: Stage I trained at 1/60 s ``implicit`` completed no carry where 0.2.0's did two of three.
TIMESTEP = 1.0 / 90.0
#: MuJoCo options of every scene: ``implicitfast`` integrates the joint damping implicitly.
#: Elliptic cones with ``impratio`` 10, as MuJoCo's documentation advises for grasping: with
#: the default soft pyramidal cones a squeezed object slid slowly out of the hands (a policy
#: trained to carry lost the object after 45-52 of 60 steps where it carried it to the end
#: with these).
PHYSICS: dict[str, str] = {
    "integrator": "implicitfast",
    "cone": "elliptic",
    "impratio": "10",
    "iterations": "50",
    "ls_iterations": "20",
}


def set_armature(model, groups: dict[str, float]) -> None:
    """Give every humanoid hinge of a compiled ``model`` the armature of its gain group in
    ``groups`` (to measure other settings on a built scene; names ``[prefix]<body>_<axis>``)."""
    for j in range(model.njnt):
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        name = model.joint(j).name.rsplit("/", 1)[-1]
        body, axis = name.rsplit("_", 1) if "_" in name else (name, "")
        if axis in HINGE_AXES and body in BODY_NAMES:
            model.dof_armature[model.jnt_dofadr[j]] = groups[gain_group(body)]


def physics_options(timestep: float = TIMESTEP) -> ET.Element:
    """The ``<option>`` every scene uses (:data:`PHYSICS` at ``timestep``)."""
    return ET.Element("option", {"timestep": _fmt(timestep), **PHYSICS})


def humanoid_model_xml(config: HumanoidConfig, timestep: float = TIMESTEP) -> str:
    """A complete model: one humanoid on a floor (for tests, demos and the shape fitter)."""
    root = ET.Element("mujoco", {"model": "synagent_humanoid"})
    ET.SubElement(root, "compiler", {"angle": "radian", "autolimits": "true"})
    root.append(physics_options(timestep))
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", {"pos": "0 0 4", "dir": "0 0 -1", "directional": "true"})
    ET.SubElement(
        world,
        "geom",
        {
            "name": "floor",
            "type": "plane",
            "size": "20 20 0.1",
            "rgba": "0.8 0.85 0.8 1",
            "contype": "1",
            "conaffinity": "1",
        },
    )
    parts = build_humanoid(config)
    world.append(parts.root)
    act = ET.SubElement(root, "actuator")
    act.extend(parts.actuators)
    return ET.tostring(root, encoding="unicode")

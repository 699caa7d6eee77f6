"""A scene: N humanoids, one object and a floor in one compiled MuJoCo model.

Collision bits keep each humanoid from colliding with itself, always let humanoids touch the
floor and the object, and let humanoids touch each other only when ``agent_collisions`` is on
(Stage I trains duplicated, overlapping agents with it off).
"""

from __future__ import annotations

import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from sb3_synagent.body.humanoid import (
    ARMATURE,
    PHYSICS,
    TIMESTEP,
    HumanoidConfig,
    build_humanoid,
    physics_options,
)
from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.body.skeleton import HandsMode
from sb3_synagent.objects.asset import ObjectAsset

#: MuJoCo's own instability warnings (it resets the data when one fires)
_INSTABILITY = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)
FLOOR_BIT = 1
OBJECT_BIT = 2
AGENT_COLOURS = (
    (0.35, 0.55, 0.9, 1.0),
    (0.4, 0.8, 0.45, 1.0),
    (0.9, 0.5, 0.35, 1.0),
    (0.75, 0.45, 0.85, 1.0),
)


def physics_record(control_hz: float, substeps: int) -> dict[str, Any]:
    """The physics a scene stepped at ``control_hz`` with ``substeps`` simulates: the step,
    the substeps and every MuJoCo option of :data:`~sb3_synagent.body.humanoid.PHYSICS`.
    A policy trained under one record meets other dynamics under another."""
    return {
        "timestep": round(1.0 / (control_hz * substeps), 9),
        "substeps": substeps,
        "armature": dict(ARMATURE),
        **PHYSICS,
    }


#: What releases before 0.3.0 simulated (their runs have no ``physics`` record): 1/120 s x 4
#: substeps at 30 Hz, armature 0.02 but on wrists and fingers.
LEGACY_PHYSICS = {
    **physics_record(30.0, 4),
    "armature": {**ARMATURE, "leg": 0.02, "toe": 0.02, "spine": 0.02, "arm": 0.02},
}


def agent_bit(i: int) -> int:
    if not 0 <= i < 29:
        raise ValueError(f"a scene holds at most 29 agents (collision bits), got index {i}")
    return 4 << i


@dataclass(frozen=True)
class SceneConfig:
    """What a scene holds.

    :param n_agents: humanoids in the scene
    :param hands: ``"none"`` or ``"full"`` for every humanoid
    :param shapes: one shape vector per agent (None = template)
    :param agent_collisions: humanoids collide with each other
    :param timestep: physics step, seconds
    """

    n_agents: int = 2
    hands: HandsMode = "none"
    shapes: tuple[tuple[float, ...] | None, ...] | None = None
    agent_collisions: bool = False
    timestep: float = TIMESTEP

    def shape_of(self, i: int) -> tuple[float, ...] | None:
        return None if self.shapes is None else self.shapes[i]


@dataclass
class AgentSlots:
    """Where one agent lives in the model's arrays."""

    prefix: str
    skeleton: Skeleton
    body_ids: np.ndarray  # (B,) model body ids in skeleton order
    qpos: slice  # free joint (7) + hinges
    qvel: slice  # free joint (6) + hinges
    ctrl: slice
    ctrl_low: np.ndarray
    ctrl_high: np.ndarray
    geom_body: dict[int, int] = field(default_factory=dict)  # geom id -> index in body_ids


#: Half-width (m) of the box around the sun (kept above the agents) that casts and takes
#: shadows.
SHADOW_BOX = 3.0


def _scene_xml(config: SceneConfig, obj: ObjectAsset) -> tuple[str, list[HumanoidConfig]]:
    n = config.n_agents
    all_agents = sum(agent_bit(i) for i in range(n))
    root = ET.Element("mujoco", {"model": "synagent_scene"})
    ET.SubElement(root, "compiler", {"angle": "radian", "autolimits": "true"})
    root.append(physics_options(config.timestep))
    ET.SubElement(root, "size", {"memory": "64M"})
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", {"offwidth": "1280", "offheight": "960"})
    ET.SubElement(visual, "quality", {"shadowsize": "2048"})
    assets = ET.SubElement(root, "asset")
    ET.SubElement(
        assets,
        "texture",
        {
            "name": "grid",
            "type": "2d",
            "builtin": "checker",
            "rgb1": "0.82 0.84 0.82",
            "rgb2": "0.7 0.72 0.7",
            "width": "256",
            "height": "256",
        },
    )
    ET.SubElement(assets, "material", {"name": "grid", "texture": "grid", "texrepeat": "8 8"})
    world = ET.SubElement(root, "worldbody")
    # the sun; its shadow map spans a box of SHADOW_BOX metres around where it stands, and
    # the renderer keeps it above the agents (envs/render.py)
    ET.SubElement(
        world,
        "light",
        {
            "name": "sun",
            "pos": "0 0 5",
            "dir": "0 0 -1",
            "directional": "true",
            "diffuse": "0.8 0.8 0.8",
        },
    )
    ET.SubElement(
        world,
        "geom",
        {
            "name": "floor",
            "type": "plane",
            "size": "30 30 0.1",
            "material": "grid",
            "contype": str(FLOOR_BIT),
            "conaffinity": str(OBJECT_BIT | all_agents),
            "condim": "3",
        },
    )
    body, meshes = obj.mjcf_body("object", contype=OBJECT_BIT, conaffinity=FLOOR_BIT | all_agents)
    assets.extend(meshes)
    world.append(body)
    actuators = ET.SubElement(root, "actuator")
    configs = []
    for i in range(n):
        others = (all_agents & ~agent_bit(i)) if config.agent_collisions else 0
        hc = HumanoidConfig(
            hands=config.hands,
            shape=config.shape_of(i),
            prefix=f"a{i}/",
            contype=agent_bit(i),
            conaffinity=FLOOR_BIT | OBJECT_BIT | others,
            rgba=AGENT_COLOURS[i % len(AGENT_COLOURS)],
        )
        parts = build_humanoid(hc)
        height = (parts.root.get("pos") or "0 0 1").split()[2]
        parts.root.set("pos", f"{3.0 * (i + 1):.3f} 0 {height}")
        world.append(parts.root)
        actuators.extend(parts.actuators)
        configs.append(hc)
    return ET.tostring(root, encoding="unicode"), configs


class Scene:
    """The compiled model and data, with each agent's and the object's slots.

    :param config: what to build
    :param obj: the object
    """

    def __init__(self, config: SceneConfig, obj: ObjectAsset):
        self.config = config
        self.object = obj
        xml, configs = _scene_xml(config, obj)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        # A directional light's shadow map spans shadowclip x the model's extent, its depth
        # znear..zfar x the extent (9 m and more with the floor's plane: 460 m of depth): at
        # that scale the map is too coarse and the floor and bodies shadow themselves in
        # speckles (shadow acne). Set in metres instead (the camera's clip planes too: 0.1 to
        # 30 m); rendering only, physics never reads them.
        extent = max(float(m.stat.extent), 1e-6)
        m.vis.map.shadowclip = SHADOW_BOX / extent
        m.vis.map.znear, m.vis.map.zfar = 0.1 / extent, 30.0 / extent
        self.object_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        jnt = m.body_jntadr[self.object_body]
        self.object_qpos = slice(m.jnt_qposadr[jnt], m.jnt_qposadr[jnt] + 7)
        self.object_qvel = slice(m.jnt_dofadr[jnt], m.jnt_dofadr[jnt] + 6)
        self.object_geoms = np.flatnonzero(m.geom_bodyid == self.object_body)
        self.agents: list[AgentSlots] = []
        for hc in configs:
            skel = hc.skeleton()
            ids = np.array(
                [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, hc.prefix + n) for n in skel.names]
            )
            root_j = m.body_jntadr[ids[0]]
            q0, v0 = m.jnt_qposadr[root_j], m.jnt_dofadr[root_j]
            nh = 3 * (len(skel.names) - 1)
            a0 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{hc.prefix}{skel.names[1]}_x")
            ctrl = slice(a0, a0 + nh)
            index = {int(b): k for k, b in enumerate(ids)}
            geom_body = {
                int(g): index[int(m.geom_bodyid[g])]
                for g in range(m.ngeom)
                if int(m.geom_bodyid[g]) in index
            }
            self.agents.append(
                AgentSlots(
                    hc.prefix,
                    skel,
                    ids,
                    slice(q0, q0 + 7 + nh),
                    slice(v0, v0 + 6 + nh),
                    ctrl,
                    m.actuator_ctrlrange[ctrl, 0].copy(),
                    m.actuator_ctrlrange[ctrl, 1].copy(),
                    geom_body,
                )
            )
        # geom -> (agent, body index) lookup for contact sorting, -1 where not an agent
        self.geom_agent = np.full(m.ngeom, -1)
        self.geom_agent_body = np.full(m.ngeom, -1)
        for i, a in enumerate(self.agents):
            for g, k in a.geom_body.items():
                self.geom_agent[g], self.geom_agent_body[g] = i, k
        #: actuator indices of every agent, agent after agent (one write for all targets)
        self.ctrl_index = np.concatenate(
            [np.arange(a.ctrl.start, a.ctrl.stop) for a in self.agents]
        )
        self.ctrl_low = np.stack([a.ctrl_low for a in self.agents])
        self.ctrl_high = np.stack([a.ctrl_high for a in self.agents])
        self.is_object_geom = np.zeros(m.ngeom, bool)
        self.is_object_geom[self.object_geoms] = True
        self.floor_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        #: wall-clock seconds spent inside mj_step (profiling: physics vs everything else)
        self.physics_seconds = 0.0

    @property
    def n_agents(self) -> int:
        return len(self.agents)

    # -- state ---------------------------------------------------------------------------
    def set_agent_state(
        self,
        i: int,
        root_pos,
        root_quat,
        angles,
        root_linvel=None,
        root_angvel=None,
        angle_vel=None,
    ) -> None:
        """Put agent ``i`` in a pose (hinge angles ``(J,)`` in actuator order)."""
        a = self.agents[i]
        q = self.data.qpos[a.qpos]
        q[:3], q[3:7], q[7:] = root_pos, root_quat, angles
        v = self.data.qvel[a.qvel]
        v[:] = 0.0
        if root_linvel is not None:
            v[:3] = root_linvel
        if root_angvel is not None:
            v[3:6] = root_angvel
        if angle_vel is not None:
            v[6:] = angle_vel

    def set_object_state(self, pos, quat, linvel=None, angvel=None) -> None:
        q = self.data.qpos[self.object_qpos]
        q[:3], q[3:] = pos, quat
        v = self.data.qvel[self.object_qvel]
        v[:] = 0.0
        if linvel is not None:
            v[:3] = linvel
        if angvel is not None:
            v[3:] = angvel

    def forward(self) -> None:
        mujoco.mj_forward(self.model, self.data)

    def reset(self) -> None:
        """Clear every piece of simulation state (time, controls, the solver's warm start,
        contacts, warnings): after this and setting a state, a step depends only on that
        state and the controls, so a seed fixes an episode exactly."""
        mujoco.mj_resetData(self.model, self.data)

    def step(self, n_substeps: int) -> bool:
        """Advance ``n_substeps`` physics steps; False if the simulation became unstable."""
        m, d = self.model, self.data
        before = sum(d.warning[w].number for w in _INSTABILITY)
        start = time.perf_counter()
        for _ in range(n_substeps):
            mujoco.mj_step(m, d)
        self.physics_seconds += time.perf_counter() - start
        # positions and velocities of bodies for the new state (collisions stay one substep old)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        # MuJoCo's own checks flag NaN, Inf and huge values of qpos, qvel and qacc
        return sum(d.warning[w].number for w in _INSTABILITY) == before

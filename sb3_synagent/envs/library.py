"""An environment's clips and what each needs, made once and kept: the scene (one per object
and set of agent shapes), its state reader and surface index, and the clip's reference.

:func:`select_clips` and :func:`check_bodies` check a config's clips when the environment is
made (not at the first reset that picks a bad one); :meth:`SceneLibrary.load` gives a clip's
:class:`Episode` parts, building them on first use (one-person clips duplicated into every
agent, or some of a clip's people played, as the config says).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from sb3_synagent.body.skeleton import body_names
from sb3_synagent.envs.config import EnvConfig
from sb3_synagent.envs.reference import Reference, build_reference
from sb3_synagent.envs.sim_state import StateReader
from sb3_synagent.motion.augment import duplicate_agent
from sb3_synagent.motion.clip import Clip
from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.objects.nearest import SurfaceIndex
from sb3_synagent.sim.scene import Scene, SceneConfig


@dataclass(frozen=True)
class Episode:
    """What an episode of one clip runs on."""

    clip: Clip  #: the clip as the agents play it (duplicated, or some of its people)
    scene: Scene
    reader: StateReader
    surface: SurfaceIndex
    ref: Reference


def select_clips(config: EnvConfig, dataset: Dataset) -> list[str]:
    """The clips ``config`` names (``clips``, or its ``subset``'s, or all) that its agents
    can play; an error names a missing clip, or says why none is usable."""
    c = config
    names = (
        list(c.clips)
        if c.clips
        else [e.name for e in dataset.clips if c.subset is None or e.subset == c.subset]
    )
    missing = set(names) - set(dataset.names())
    if missing:
        raise KeyError(f"{c.dataset}: no clip named '{sorted(missing)[0]}'")
    entries = {e.name: e for e in dataset.clips}
    if c.clip_agents is not None:
        if len(c.clip_agents) != c.n_agents:
            raise ValueError(
                f"clip_agents {list(c.clip_agents)} names {len(c.clip_agents)} of a clip's "
                f"people for {c.n_agents} agent(s): name one per agent"
            )
        usable = [n for n in names if entries[n].n_agents > max(c.clip_agents)]
        if not usable:
            raise ValueError(
                f"{c.dataset}: no clip among the selected ones has person "
                f"{max(c.clip_agents)} (clip_agents {list(c.clip_agents)})"
            )
        return usable
    usable = [
        n
        for n in names
        if entries[n].n_agents == c.n_agents or (c.duplicate and entries[n].n_agents == 1)
    ]
    if not usable:
        raise ValueError(
            f"{c.dataset}: no clip with {c.n_agents} agent(s) among the selected ones"
            + (
                ""
                if c.duplicate
                else f" (duplicate=True turns 1-person clips into {c.n_agents}-agent ones)"
            )
        )
    return usable


def check_bodies(config: EnvConfig, dataset: Dataset, names: list[str]) -> None:
    """Every clip of ``names`` has the bodies of the config's humanoid (``hands``), read from
    the clip headers."""
    needed = body_names(config.hands)
    files = {e.name: e.file for e in dataset.clips}
    for name in names:
        header = Clip.read_header(dataset.root / files[name])
        for agent in header.get("agents", []):
            missing = [b for b in needed if b not in agent["body_names"]]
            if missing:
                raise ValueError(
                    f"{dataset.root}: clip '{name}' has no '{missing[0]}' body "
                    f"({len(missing)} of the {len(needed)} bodies of a hands="
                    f"'{config.hands}' humanoid are missing: the clip was made "
                    "without fingers). Use hands='none', or retarget the source with "
                    "'synagent retarget --hands full'"
                )


def agent_shapes(config: EnvConfig, clip: Clip) -> tuple | None:
    """The agents' shape vectors for ``clip`` (None: the template body)."""
    shape = config.agent_shape
    if shape is None:
        return None
    if shape != "clip":
        return (tuple(shape),) * config.n_agents
    if any(a.shape is None for a in clip.agents):
        raise ValueError(
            f"clip '{clip.name}' was not made on our humanoid, so "
            "agent_shape='clip' has no shape to take; retarget it first"
        )
    return tuple(tuple(float(v) for v in a.shape) for a in clip.agents)  # type: ignore[union-attr]


def check_clip_pool(names, known, where: str = "this scene") -> list[str]:
    """``names`` as a list, or a ValueError naming the first one not in ``known`` (or saying
    that at least one is needed): what ``set_clips`` accepts."""
    unknown = sorted(set(names) - set(known))
    if unknown or not names:
        raise ValueError(
            f"set_clips: '{unknown[0]}' is not one of {where}'s clips"
            if unknown
            else "set_clips needs at least one clip"
        )
    return list(names)


class SceneLibrary:
    """The clips of ``config`` in ``dataset`` (checked now) and their episodes' parts."""

    def __init__(self, config: EnvConfig, dataset: Dataset):
        self.config, self.dataset = config, dataset
        self.clip_names = select_clips(config, dataset)
        check_bodies(config, dataset, self.clip_names)
        self.scenes: dict[tuple, Scene] = {}  #: by (object, agent shapes)
        self.readers: dict[tuple, StateReader] = {}
        self.surfaces: dict[tuple, SurfaceIndex] = {}
        self.refs: dict[str, Reference] = {}  #: by clip name
        self.clips: dict[str, Clip] = {}

    def clip(self, name: str) -> Clip:
        """``name`` as the agents play it: some of its people (``clip_agents``), or a
        one-person clip duplicated into every agent."""
        c = self.config
        if name not in self.clips:
            clip = self.dataset.clip(name)
            if c.clip_agents is not None:
                clip = clip.with_agents([clip.agents[i] for i in c.clip_agents])
            if clip.n_agents == 1 and c.n_agents > 1:
                asset = self.dataset.object_asset(clip.object_name)
                rng = np.random.default_rng(zlib.crc32(name.encode()))
                dup = [
                    duplicate_agent(
                        clip,
                        rng=rng,
                        max_offset=c.duplicate_offset,
                        surface_points=asset.surface_points,
                    ).agents[1]
                    for _ in range(c.n_agents - 1)
                ]
                clip = clip.with_agents(clip.agents + dup)
            self.clips[name] = clip
        return self.clips[name]

    def load(self, name: str) -> Episode:
        """The parts of an episode of clip ``name``, built on first use."""
        c = self.config
        clip = self.clip(name)
        key = (clip.object_name, agent_shapes(c, clip))
        if key not in self.scenes:
            scene = Scene(
                SceneConfig(
                    c.n_agents,
                    c.hands,
                    key[1],
                    c.agent_collisions,
                    1.0 / (c.control_hz * c.substeps),
                ),
                self.dataset.object_asset(clip.object_name),
            )
            self.scenes[key] = scene
            self.readers[key] = StateReader(scene)
            self.surfaces[key] = SurfaceIndex(scene.object.surface_points)
        scene = self.scenes[key]
        if name not in self.refs:
            skels = [a.skeleton for a in scene.agents]
            self.refs[name] = build_reference(
                clip, skels, scene.object.surface_points, c.control_hz, c.transfer
            )
        return Episode(clip, scene, self.readers[key], self.surfaces[key], self.refs[name])

"""Rendered frames without shadow acne: the speckles that scattered over the far floor (and
striped the bodies) came from a directional light's shadow map spanning the model's whole
extent; the map is now a few metres around the agents, its depth range in metres."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.slow


def _frames(dataset_root):
    """The first frame of a pair scene as rendered, and the same view without shadows."""
    import mujoco

    from sb3_synagent.envs import CoopManipulationEnv, EnvConfig
    from sb3_synagent.motion import Dataset

    clips = [e.name for e in Dataset.load(dataset_root).clips if e.n_agents == 2]
    config = EnvConfig(
        str(dataset_root), n_agents=2, hands="none", clips=clips[:1], render_size=(640, 480)
    )
    env = CoopManipulationEnv(config, render_mode="rgb_array")
    env.reset(seed=0)
    lit = env.render().astype(np.int32)
    view = env._renderer.renderer  # the same renderer, camera and state, shadows off
    view.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    unlit = view.render().astype(np.int32)
    env.close()
    return lit, unlit


def speckles(lit: np.ndarray, unlit: np.ndarray, largest: int = 30, gap: int = 3) -> int:
    """Pixels of floor speckles: pieces of floor (grey in the frame without shadows; bodies
    and objects are coloured) darker with shadows than without by more than 40 levels, of at
    most ``largest`` pixels, standing alone: more than ``gap`` pixels from anything that is
    not floor and from any larger shadow (a real shadow on the floor is one piece under each
    body, its broken edge next to the body that casts it)."""
    from scipy import ndimage

    floor = (unlit.max(axis=2) - unlit.min(axis=2) < 12) & (unlit.mean(axis=2) > 100)
    dark = floor & ((unlit - lit).max(axis=2) > 40)
    labels, n = ndimage.label(dark)
    sizes = np.asarray(ndimage.sum(dark, labels, range(1, n + 1)))
    big = np.isin(labels, 1 + np.flatnonzero(sizes > largest))
    near = ndimage.binary_dilation(~floor | big, iterations=gap)
    alone = [i + 1 for i in np.flatnonzero(sizes <= largest) if not near[labels == i + 1].any()]
    return int(np.isin(labels, alone).sum())


def test_speckles_counts_small_islands_by_hand():
    unlit = np.full((20, 20, 3), 200)
    unlit[0, 19] = (200, 40, 40)  # a red body, not floor: its shading is no speckle
    lit = unlit.copy()
    lit[0, 19] = 0
    lit[0, 17] = 0  # floor shadow next to the body: a shadow's edge
    lit[0, 0] = 0  # a one-pixel speckle
    lit[2, 5:7] = 0  # a two-pixel one
    lit[14:20, 0:20] = 50  # a large shadow ...
    lit[12, 3] = 0  # ... and a bit of it 2 pixels off
    assert speckles(lit, unlit) == 3


def test_a_pair_scene_renders_its_shadows_without_acne(agent_dataset):
    lit, unlit = _frames(agent_dataset.root)
    assert (unlit - lit).max(axis=2).max() > 40  # the scene does cast shadows
    assert speckles(lit, unlit) <= 3

"""Headless rendering of a scene (``MUJOCO_GL=egl``), videos and PNG contact sheets."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from sb3_synagent.sim.scene import Scene


@dataclass
class SceneRenderer:
    """A MuJoCo renderer with a camera that follows the agents and the object."""

    renderer: mujoco.Renderer
    camera: mujoco.MjvCamera
    frame: np.ndarray | None = None

    def close(self) -> None:
        self.renderer.close()


def _look_at(scene: Scene) -> np.ndarray:
    d = scene.data
    pts = [d.xpos[a.body_ids[0]] for a in scene.agents] + [d.xpos[scene.object_body]]
    return np.mean(pts, axis=0)


#: a marker: position (3,), radius (m), RGBA
Marker = tuple[np.ndarray, float, tuple[float, float, float, float]]


def _add_markers(scene: mujoco.MjvScene, markers: list[Marker]) -> None:
    """Spheres drawn over the scene (not simulated), as many as the scene has room for."""
    for pos, radius, rgba in markers:
        if scene.ngeom >= scene.maxgeom:
            return
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom],
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.array([radius, 0.0, 0.0]),
            np.asarray(pos, np.float64),
            np.eye(3).reshape(-1),
            np.asarray(rgba, np.float32),
        )
        scene.ngeom += 1


def _sun_above(view: mujoco.MjvScene, lookat: np.ndarray) -> None:
    """Directional lights moved to stand 5 m above ``lookat``: a directional light's shadow
    map covers only a box around the light (``Scene``'s ``shadowclip``, small for depth
    precision), so it must stand where the agents are."""
    for i in range(view.nlight):
        light = view.lights[i]
        if light.type == mujoco.mjtLightType.mjLIGHT_DIRECTIONAL:
            light.pos[:] = (lookat[0], lookat[1], 5.0)


def render_scene(
    scene: Scene,
    existing: SceneRenderer | None,
    size: tuple[int, int],
    distance: float = 4.0,
    azimuth: float = 135.0,
    elevation: float = -20.0,
    markers: list[Marker] | None = None,
) -> SceneRenderer:
    """Render the scene's current state into ``.frame`` (``(H, W, 3)`` uint8), with
    ``markers`` (spheres: a commanded path) drawn over it."""
    if existing is None:
        width, height = size
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
        existing = SceneRenderer(mujoco.Renderer(scene.model, height, width), cam)
    existing.camera.lookat[:] = _look_at(scene)
    existing.camera.lookat[2] = 0.8
    existing.renderer.update_scene(scene.data, existing.camera)
    _sun_above(existing.renderer.scene, existing.camera.lookat)
    if markers:
        _add_markers(existing.renderer.scene, markers)
    existing.frame = existing.renderer.render().copy()
    return existing


def require_video() -> None:
    """Check, before any work, that videos can be written (the optional ``render`` extra)."""
    try:
        import imageio  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise ValueError(
            "writing videos needs imageio and imageio-ffmpeg: pip install 'sb3-synagent[render]'"
        ) from None


def write_video(frames: list[np.ndarray], path: str | Path, fps: float) -> None:
    """Frames to an H.264 mp4 (imageio-ffmpeg ships its own ffmpeg binary)."""
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    with imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
        for f in frames:
            writer.append_data(f)  # type: ignore[attr-defined]
    tmp.replace(path)


def contact_sheet(
    frames: list[np.ndarray], path: str | Path, columns: int = 4, count: int = 8
) -> np.ndarray:
    """A PNG grid of ``count`` frames evenly spread over the list; returns the image."""
    import imageio.v2 as imageio

    idx = np.linspace(0, len(frames) - 1, min(count, len(frames))).astype(int)
    tiles = [frames[i] for i in idx]
    rows = -(-len(tiles) // columns)
    h, w = tiles[0].shape[:2]
    sheet = np.full((rows * h, columns * w, 3), 255, np.uint8)
    for k, tile in enumerate(tiles):
        r, c = divmod(k, columns)
        sheet[r * h : (r + 1) * h, c * w : (c + 1) * w] = tile
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.png")
    imageio.imwrite(tmp, sheet)
    tmp.replace(path)
    return sheet

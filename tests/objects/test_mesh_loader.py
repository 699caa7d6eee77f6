import mujoco
import numpy as np
import pytest
import trimesh

from sb3_synagent.objects import load_mesh_object, object_from_points, object_model_xml
from sb3_synagent.objects.mesh_loader import DecompositionSettings

from ..conftest import OMOMO, need_shared

REAL = ("largebox", "largetable", "plasticbox", "woodchair")


def _l_shape(path):
    a = trimesh.creation.box(extents=(0.6, 0.2, 0.2))
    b = trimesh.creation.box(extents=(0.2, 0.2, 0.5))
    b.apply_translation((0.2, 0.0, 0.35))
    trimesh.util.concatenate([a, b]).export(path)
    return path


def _sim(asset, seconds=2.0):
    m = mujoco.MjModel.from_xml_string(object_model_xml(asset))
    d = mujoco.MjData(m)
    d.qpos[2] = -asset.bounds[0, 2] + 0.02
    for _ in range(int(seconds / m.opt.timestep)):
        mujoco.mj_step(m, d)
        assert np.all(np.isfinite(d.qacc))
    return d


def test_obj_is_decomposed_cached_and_simulates(tmp_path):
    path = _l_shape(tmp_path / "ell.obj")
    settings = DecompositionSettings(max_faces=500)
    a = load_mesh_object(path, settings=settings, cache=tmp_path / "cache", mass=3.0)
    assert len(a.parts) >= 2 and a.mass == 3.0
    cached = list((tmp_path / "cache").glob("*.npz"))
    assert len(cached) == 1
    b = load_mesh_object(path, settings=settings, cache=tmp_path / "cache", mass=3.0)
    assert len(b.parts) == len(a.parts)
    d = _sim(a)
    assert np.abs(d.qvel).max() < 0.5


def test_corrupt_cache_is_rebuilt(tmp_path):
    path = _l_shape(tmp_path / "ell.obj")
    settings = DecompositionSettings(max_faces=500)
    load_mesh_object(path, settings=settings, cache=tmp_path / "c")
    (cached,) = (tmp_path / "c").glob("*.npz")
    cached.write_bytes(b"garbage")
    again = load_mesh_object(path, settings=settings, cache=tmp_path / "c")
    assert len(again.parts) >= 1


def test_bad_mesh_file_names_the_file(tmp_path):
    bad = tmp_path / "broken.obj"
    bad.write_text("this is not a mesh\n")
    with pytest.raises(ValueError, match="broken.obj"):
        load_mesh_object(bad, cache=tmp_path / "c")


def test_object_from_points_is_their_hull():
    pts = np.random.default_rng(0).uniform(-0.2, 0.2, (300, 3))
    a = object_from_points(pts, "blob")
    assert len(a.parts) == 1
    _sim(a, 1.0)
    with pytest.raises(ValueError, match="blob"):
        object_from_points(pts[:2], "blob")


@pytest.mark.slow
@pytest.mark.parametrize("name", REAL)
def test_real_omomo_objects_load_and_simulate(name, tmp_path):
    folder = need_shared(OMOMO / "objects" / name)
    pts = np.load(folder / "sample_points.npy")
    a = load_mesh_object(folder / f"{name}.obj", surface_points=pts, cache=tmp_path)
    assert a.surface_points.shape == (340, 3) and len(a.parts) >= 1
    d = _sim(a, 2.0)
    assert np.abs(d.qvel[:3]).max() < 1.0

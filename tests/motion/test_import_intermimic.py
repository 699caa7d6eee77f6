import numpy as np
import pytest
import torch

from sb3_synagent.body.skeleton import BODY_NAMES, FINGER_BODIES
from sb3_synagent.common.rotations import euler_xyz_to_matrix, quat_from_xyzw
from sb3_synagent.motion import Dataset, MotionFormatError
from sb3_synagent.motion.importers import import_intermimic, read_intermimic

from ..conftest import OMOMO, need_shared
from .helpers import intermimic_tensor


class Evil:
    """An arbitrary pickled object: loading with weights_only must refuse it."""


@pytest.fixture(scope="module")
def good_tensor(synth_dataset):
    solo = next(c for c in synth_dataset.iter_clips() if c.n_agents == 1)
    return intermimic_tensor(solo), solo


def _write(path, x):
    torch.save(torch.as_tensor(x, dtype=torch.float32), path)
    return path


def test_good_file_reads_back_our_clip(good_tensor, tmp_path):
    x, solo = good_tensor
    clip = read_intermimic(_write(tmp_path / "s1_box_000.pt", x))
    assert clip.object_name == "box" and clip.subset == "s1" and clip.fps == 30.0
    a, b = clip.agents[0], solo.agents[0]
    body = [i for i, n in enumerate(BODY_NAMES) if n not in FINGER_BODIES]
    np.testing.assert_allclose(a.body_pos[:, body], b.body_pos[:, body], atol=1e-5)
    np.testing.assert_allclose(np.abs((a.body_quat * b.body_quat).sum(-1)), 1.0, atol=1e-5)
    np.testing.assert_allclose(
        euler_xyz_to_matrix(a.joint_angles), euler_xyz_to_matrix(b.joint_angles), atol=1e-4
    )
    np.testing.assert_array_equal(a.contact, b.contact)


def _bad(x, kind):
    x = x.copy()
    if kind == "shape":
        return x[:, :500]
    if kind == "nan":
        x[4, 200] = np.nan
    elif kind == "inf":
        x[0, 0] = np.inf
    elif kind == "quat":
        x[2, 3:7] *= 1.5
    elif kind == "labels":
        x[1, 340] = 0.5
    elif kind == "frames":
        return x[:1]
    return x


@pytest.mark.parametrize(
    "kind,field",
    [
        ("shape", "<tensor>"),
        ("nan", "body_pos"),
        ("inf", "root_pos"),
        ("quat", "root_quat_xyzw"),
        ("labels", "contact_labels"),
        ("frames", "<tensor>"),
    ],
)
def test_each_kind_of_bad_input_is_named(good_tensor, tmp_path, kind, field):
    path = _write(tmp_path / "s1_box_000.pt", _bad(good_tensor[0], kind))
    with pytest.raises(MotionFormatError) as err:
        read_intermimic(path)
    assert err.value.field.startswith(field) and "s1_box_000.pt" in str(err.value)


def test_absurd_fps_unknown_object_and_bad_names(good_tensor, tmp_path):
    path = _write(tmp_path / "s1_box_000.pt", good_tensor[0])
    with pytest.raises(MotionFormatError, match="fps"):
        read_intermimic(path, fps=1000.0)
    with pytest.raises(MotionFormatError, match="unknown object 'box'"):
        read_intermimic(path, known_objects={"chair"})
    odd = _write(tmp_path / "whatever.pt", good_tensor[0])
    with pytest.raises(MotionFormatError, match="file name"):
        read_intermimic(odd)


def test_non_tensor_payload_is_refused_without_unpickling(tmp_path):
    path = tmp_path / "s1_box_000.pt"
    torch.save({"not": "a tensor"}, path)
    with pytest.raises(MotionFormatError, match="expected one tensor"):
        read_intermimic(path)
    torch.save(Evil(), path)
    with pytest.raises(MotionFormatError, match="weights_only"):
        read_intermimic(path)


def test_mixed_folder_imports_good_files_and_names_bad_ones(good_tensor, tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    x = good_tensor[0]
    _write(src / "s1_box_small_000.pt", x)  # name has an underscore in the object: bad name
    _write(src / "s1_woodchair_000.pt", x)
    _write(src / "s1_woodchair_001.pt", _bad(x, "nan"))
    _write(src / "s1_spaceship_000.pt", x)
    report = import_intermimic(src, tmp_path / "out", catalogue=True)
    assert [c.name for c in report.clips] == ["s1_woodchair_000"]
    bad = dict(report.failures)
    assert set(bad) == {
        str(src / n) for n in ("s1_box_small_000.pt", "s1_woodchair_001.pt", "s1_spaceship_000.pt")
    }
    assert "unknown object 'spaceship'" in bad[str(src / "s1_spaceship_000.pt")]
    ds = Dataset.load(tmp_path / "out")
    assert ds.names() == ["s1_woodchair_000"] and "woodchair" in ds.objects
    with pytest.raises(MotionFormatError):
        import_intermimic(src, tmp_path / "strict", strict=True, catalogue=True)


@pytest.mark.slow
def test_the_38_real_clips_import(tmp_path):
    need_shared(OMOMO / "clips")
    report = import_intermimic(OMOMO / "clips", tmp_path / "real", OMOMO / "objects")
    assert report.ok and len(report.clips) == 38
    x = torch.load(OMOMO / "clips" / "sub8_largebox_000.pt", weights_only=True).detach().numpy()
    clip = Dataset.load(tmp_path / "real").clip("sub8_largebox_000")
    a = clip.agents[0]
    stored = quat_from_xyzw(x[:, 383:591].reshape(len(x), 52, 4))
    np.testing.assert_allclose(np.abs((a.body_quat * stored).sum(-1)), 1.0, atol=1e-5)
    body = [i for i, n in enumerate(BODY_NAMES) if n not in FINGER_BODIES]
    np.testing.assert_allclose(
        a.body_pos[:, body], x[:, 162:318].reshape(len(x), 52, 3)[:, body], atol=1e-6
    )
    # recomputed fingers sit at the hands, a few centimetres beyond the wrists
    wrist = a.body_pos[:, BODY_NAMES.index("L_Wrist")]
    tip = a.body_pos[:, BODY_NAMES.index("L_Middle3")]
    assert np.all(np.linalg.norm(tip - wrist, axis=1) < 0.2)

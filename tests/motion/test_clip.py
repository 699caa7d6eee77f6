import json

import numpy as np
import pytest

from sb3_synagent.motion import Clip, Dataset, MotionFormatError
from sb3_synagent.motion.dataset import MANIFEST


@pytest.fixture()
def clip(synth_dataset):
    return synth_dataset.clip(synth_dataset.names()[0])


def test_round_trip_is_exact_to_float32(clip, tmp_path):
    clip.save(tmp_path / "c.npz")
    back = Clip.load(tmp_path / "c.npz")
    assert back.name == clip.name and back.fps == clip.fps and back.subset == clip.subset
    a, b = clip.agents[0], back.agents[0]
    np.testing.assert_allclose(b.body_pos, a.body_pos, atol=1e-6)
    np.testing.assert_allclose(b.joint_angles, a.joint_angles, atol=1e-6)
    np.testing.assert_array_equal(b.contact, a.contact)
    assert b.skeleton == "synagent" and b.shape is not None
    with np.load(tmp_path / "c.npz", allow_pickle=False) as z:  # no pickle needed to read it
        assert "header" in z.files


@pytest.mark.parametrize(
    "mutate,field",
    [
        (lambda c: c.agents[0].body_pos.__setitem__((3, 2, 1), np.nan), "agent0_body_pos"),
        (
            lambda c: setattr(c.agents[0], "body_pos", c.agents[0].body_pos[:, :5]),
            "agent0_body_pos",
        ),
        (lambda c: c.agents[0].body_quat.__setitem__((0, 0), [2.0, 0, 0, 0]), "agent0_body_quat"),
        (lambda c: c.object_quat.__setitem__(1, [0.5, 0.5, 0.5, 0.0]), "object_quat"),
        (lambda c: setattr(c, "fps", 5000.0), "fps"),
        (lambda c: c.agents[0].contact.__setitem__((0, 0), 3), "agent0_contact"),
        (lambda c: setattr(c, "object_pos", c.object_pos[:, :2]), "object_pos"),
    ],
)
def test_bad_fields_are_named(clip, tmp_path, mutate, field):
    mutate(clip)
    with pytest.raises(MotionFormatError) as err:
        clip.save(tmp_path / "bad.npz")
    assert err.value.field == field and "bad.npz" in str(err.value)
    assert not (tmp_path / "bad.npz").exists()


def test_unreadable_file_is_named(tmp_path):
    (tmp_path / "x.npz").write_bytes(b"nope")
    with pytest.raises(MotionFormatError, match="x.npz"):
        Clip.load(tmp_path / "x.npz")


def test_manifest_unknown_key_names_key_and_file(synth_dataset, tmp_path):
    raw = json.loads((synth_dataset.root / MANIFEST).read_text())
    raw["colour"] = "blue"
    (tmp_path / MANIFEST).write_text(json.dumps(raw))
    with pytest.raises(MotionFormatError) as err:
        Dataset.load(tmp_path)
    assert err.value.field == "colour" and MANIFEST in str(err.value)
    raw.pop("colour")
    raw["clips"][0]["speed"] = 1
    (tmp_path / MANIFEST).write_text(json.dumps(raw))
    with pytest.raises(MotionFormatError, match=r"clips\[0\]\.speed"):
        Dataset.load(tmp_path)


def test_missing_manifest_says_how_to_make_one(tmp_path):
    with pytest.raises(FileNotFoundError, match="synagent data synth"):
        Dataset.load(tmp_path)


def test_dataset_refuses_to_overwrite_and_lists_clips(synth_dataset):
    with pytest.raises(FileExistsError):
        Dataset.create(synth_dataset.root)
    ds = Dataset.load(synth_dataset.root)
    assert ds.names() == synth_dataset.names()
    assert {c.name for c in ds.iter_clips()} == set(ds.names())

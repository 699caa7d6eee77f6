import joblib
import numpy as np
import pytest

from sb3_synagent.body.skeleton import BODY_NAMES, FINGER_BODIES
from sb3_synagent.common.rotations import quat_to_matrix, rot_x, rot_z
from sb3_synagent.motion import Dataset, MotionFormatError
from sb3_synagent.motion.importers import (
    PickleNotAllowedError,
    import_omomo_raw,
    read_omomo_raw,
)
from sb3_synagent.objects import make_object

from .helpers import smpl_params

BODY = [i for i, n in enumerate(BODY_NAMES) if n not in FINGER_BODIES]


@pytest.fixture(scope="module")
def sequence(synth_dataset):
    clip = next(c for c in synth_dataset.iter_clips() if c.n_agents == 1)
    root, aa, rest = smpl_params(clip.agents[0])
    t = clip.n_frames
    seq = {
        "seq_name": "sub3_woodchair_007",
        "betas": np.zeros((1, 16)),
        "gender": "male",
        "trans": root,
        "root_orient": aa[:, 0],
        "pose_body": aa[:, 1:].reshape(t, 63),
        "rest_offsets": np.concatenate([rest, np.zeros((2, 3))]),
        "trans2joint": np.zeros(3),
        "obj_trans": clip.object_pos[:, :, None],
        "obj_rot": quat_to_matrix(clip.object_quat),
        "obj_scale": np.ones(t),
        "obj_com_pos": clip.object_pos,
    }
    return seq, clip


def _points(name, scale):
    return make_object(name).surface_points * scale


def _dump(path, seqs):
    joblib.dump(dict(enumerate(seqs)), path)
    return path


def test_pickle_needs_an_explicit_opt_in(sequence, tmp_path):
    path = _dump(tmp_path / "train.p", [sequence[0]])
    with pytest.raises(PickleNotAllowedError, match="allow_pickle=True"):
        read_omomo_raw(path)


def test_sequence_reproduces_the_source_motion(sequence, tmp_path):
    seq, clip = sequence
    report, scales = read_omomo_raw(
        _dump(tmp_path / "train.p", [seq]), allow_pickle=True, object_points=_points
    )
    assert report.ok and scales == {"woodchair": 1.0}
    got = report.clips[0]
    assert got.name == "sub3_woodchair_007" and got.subset == "sub3"
    a, b = got.agents[0], clip.agents[0]
    np.testing.assert_allclose(a.body_pos[:, BODY], b.body_pos[:, BODY], atol=1e-6)
    np.testing.assert_allclose(
        np.abs((a.body_quat[:, BODY] * b.body_quat[:, BODY]).sum(-1)), 1.0, atol=1e-6
    )
    assert (a.contact == 1).any()  # derived from distances to the object


def test_hand_worked_upright_t_pose_faces_minus_y(sequence, tmp_path):
    seq = dict(sequence[0])
    t = len(seq["trans"])
    seq["root_orient"] = np.tile([np.pi / 2, 0.0, 0.0], (t, 1))  # SMPL y-up -> world z-up
    seq["pose_body"] = np.zeros((t, 63))
    report, _ = read_omomo_raw(_dump(tmp_path / "t.p", [seq]), allow_pickle=True)
    a = report.clips[0].agents[0]
    np.testing.assert_allclose(quat_to_matrix(a.body_quat[0, 0]), rot_z(-np.pi / 2), atol=1e-9)
    head = a.body_pos[0, BODY_NAMES.index("Head")] - a.body_pos[0, 0]
    assert head[2] > 0.4 and abs(head[0]) < 0.05  # straight up
    np.testing.assert_allclose(rot_x(np.pi / 2) @ np.array([0, 1.0, 0]), [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize(
    "edit,field",
    [
        (lambda s: s.pop("pose_body"), "pose_body"),
        (lambda s: s.__setitem__("trans", s["trans"][:, :2]), "trans"),
        (lambda s: s["root_orient"].__setitem__((2, 0), np.nan), "root_orient"),
        (lambda s: s.__setitem__("obj_scale", np.linspace(1, 2, len(s["trans"]))), "obj_scale"),
        (lambda s: s.__setitem__("obj_rot", s["obj_rot"] * 2), "obj_rot"),
        (lambda s: s.__setitem__("seq_name", "nonsense"), "seq_name"),
    ],
)
def test_each_kind_of_bad_sequence_is_named(sequence, tmp_path, edit, field):
    seq = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in sequence[0].items()}
    edit(seq)
    path = _dump(tmp_path / "bad.p", [seq])
    with pytest.raises(MotionFormatError) as err:
        read_omomo_raw(path, allow_pickle=True, strict=True)
    assert err.value.field == field and "bad.p" in str(err.value)


def test_absurd_fps_is_refused(sequence, tmp_path):
    path = _dump(tmp_path / "train.p", [sequence[0]])
    with pytest.raises(MotionFormatError, match="fps"):
        read_omomo_raw(path, allow_pickle=True, fps=2.0)


def test_mixed_file_keeps_good_sequences(sequence, tmp_path):
    good = sequence[0]
    unknown = dict(good, seq_name="sub3_spaceship_000")
    broken = dict(good, seq_name="sub3_woodchair_008", trans=good["trans"][:, :1])
    path = _dump(tmp_path / "mixed.p", [good, unknown, broken])
    report = import_omomo_raw(path, tmp_path / "out", allow_pickle=True, catalogue=True)
    assert [c.name for c in report.clips] == ["sub3_woodchair_007"]
    reasons = " | ".join(why for _, why in report.failures)
    assert "spaceship" in reasons and "'trans'" in reasons and len(report.failures) == 2
    assert Dataset.load(tmp_path / "out").names() == ["sub3_woodchair_007"]

import numpy as np
import pytest

from sb3_synagent.body.skeleton import BODY_NAMES
from sb3_synagent.common.rotations import quat_to_matrix, rot_x
from sb3_synagent.motion import Dataset, MotionFormatError
from sb3_synagent.motion.importers import (
    PickleNotAllowedError,
    import_core4d,
    read_core4d_sequence,
)
from sb3_synagent.motion.importers.smpl import SMPL_BODY_JOINTS
from sb3_synagent.objects import make_object

from .helpers import smpl_params

Y_UP = rot_x(np.pi / 2)  # y-up source world -> our z-up world


def _write_sequence(folder, clip, world=Y_UP):
    folder.mkdir(parents=True)
    for i, agent in enumerate(clip.agents):
        root, aa, _ = smpl_params(agent, world)
        t = clip.n_frames
        joints = np.zeros((t, 127, 3))
        joints[:, :22] = agent.body_pos[:, [BODY_NAMES.index(n) for n in SMPL_BODY_JOINTS]] @ world
        joints[:, 25:40] = agent.body_pos[:, 18:33] @ world
        joints[:, 40:55] = agent.body_pos[:, 37:52] @ world
        data = {
            "betas": np.zeros((t, 10)),
            "global_orient": aa[:, 0],
            "transl": root,
            "body_pose": aa[:, 1:],
            "left_hand_pose": np.zeros((t, 12)),
            "right_hand_pose": np.zeros((t, 12)),
            "joints": joints,
        }
        np.savez(folder / f"person{i + 1}_poses.npz", arr_0=np.array(data, dtype=object))
    tf = np.tile(np.eye(4), (clip.n_frames, 1, 1))
    tf[:, :3, :3] = world.T @ quat_to_matrix(clip.object_quat)
    tf[:, :3, 3] = clip.object_pos @ world
    np.save(folder / "object_poses.npy", tf)
    return folder


@pytest.fixture(scope="module")
def pair_clip(synth_dataset):
    return next(c for c in synth_dataset.iter_clips() if c.n_agents == 2)


def test_two_people_and_the_y_up_world_convert(pair_clip, tmp_path):
    folder = _write_sequence(tmp_path / "seq001", pair_clip)
    pts = make_object(pair_clip.object_name).surface_points
    clip = read_core4d_sequence(
        folder,
        fps=30.0,
        up_axis="y",
        object_name=pair_clip.object_name,
        surface_points=pts,
        allow_pickle=True,
    )
    assert clip.n_agents == 2 and clip.meta["up_axis_given"] == "y"
    np.testing.assert_allclose(clip.object_pos, pair_clip.object_pos, atol=1e-9)
    for got, want in zip(clip.agents, pair_clip.agents):
        np.testing.assert_allclose(got.body_pos, want.body_pos, atol=1e-9)
        body = [BODY_NAMES.index(n) for n in SMPL_BODY_JOINTS]
        np.testing.assert_allclose(
            np.abs((got.body_quat[:, body] * want.body_quat[:, body]).sum(-1)), 1.0, atol=1e-6
        )
        assert (got.contact == 1).any()


def test_pickle_opt_in_fps_and_up_axis_are_required(pair_clip, tmp_path):
    folder = _write_sequence(tmp_path / "seq", pair_clip)
    with pytest.raises(PickleNotAllowedError):
        read_core4d_sequence(folder, 30.0, "y", "table_large")
    with pytest.raises(MotionFormatError, match="up_axis"):
        read_core4d_sequence(folder, 30.0, "x", "table_large", allow_pickle=True)
    with pytest.raises(MotionFormatError, match="fps"):
        read_core4d_sequence(folder, 0.5, "y", "table_large", allow_pickle=True)


@pytest.mark.parametrize(
    "breakage,field",
    [
        ("no_person2", "person2_poses.npz"),
        ("nan_transl", "transl"),
        ("few_joints", "joints"),
        ("bad_object_pose", "poses"),
        ("no_object", "object_poses.npy"),
    ],
)
def test_each_kind_of_bad_sequence_is_named(pair_clip, tmp_path, breakage, field):
    folder = _write_sequence(tmp_path / "seq", pair_clip)
    p2 = folder / "person2_poses.npz"
    if breakage == "no_person2":
        p2.unlink()
    elif breakage in ("nan_transl", "few_joints"):
        data = np.load(p2, allow_pickle=True)["arr_0"].item()
        if breakage == "nan_transl":
            data["transl"][5, 1] = np.nan
        else:
            data["joints"] = data["joints"][:, :30]
        np.savez(p2, arr_0=np.array(data, dtype=object))
    elif breakage == "bad_object_pose":
        tf = np.load(folder / "object_poses.npy")
        tf[:, :3, :3] *= 3
        np.save(folder / "object_poses.npy", tf)
    else:
        (folder / "object_poses.npy").unlink()
    with pytest.raises(MotionFormatError) as err:
        read_core4d_sequence(folder, 30.0, "y", "table_large", allow_pickle=True)
    assert err.value.field == field


def test_unknown_object_is_named(pair_clip, tmp_path):
    _write_sequence(tmp_path / "src" / "a", pair_clip)
    with pytest.raises(KeyError, match="unknown object 'spaceship'"):
        import_core4d(
            tmp_path / "src",
            tmp_path / "out",
            30.0,
            "y",
            "spaceship",
            allow_pickle=True,
            catalogue=True,
        )


def test_folder_of_sequences_skips_bad_ones(pair_clip, tmp_path):
    src = tmp_path / "src"
    _write_sequence(src / "a", pair_clip)
    _write_sequence(src / "b", pair_clip)
    (src / "b" / "person1_poses.npz").unlink()
    report = import_core4d(
        src,
        tmp_path / "out",
        fps=30.0,
        up_axis="y",
        object_name=pair_clip.object_name,
        allow_pickle=True,
        catalogue=True,
    )
    assert [c.name for c in report.clips] == ["a"] and len(report.failures) == 1
    assert Dataset.load(tmp_path / "out").clip("a").n_agents == 2

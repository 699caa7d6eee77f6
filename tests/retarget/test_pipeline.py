"""Retargeting synthetic clips made on other bodies: the acceptance checks in small, the pair
solved jointly, the dataset driver, the CLI and the environment reading the result."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from sb3_synagent.cli.main import main
from sb3_synagent.motion.dataset import Dataset
from sb3_synagent.retarget.batch import retarget_dataset, retarget_one
from sb3_synagent.retarget.pipeline import RetargetConfig, retarget_clip
from sb3_synagent.retarget.report import summarize

FRAMES = (100, 220)  # approach, grasp and lift: contacts on most frames


@pytest.fixture(scope="module")
def short_dataset(synth_dataset, tmp_path_factory):
    """The synthetic clips (bodies other than the agent's) cut to 120 frames each."""
    ds = Dataset.create(tmp_path_factory.mktemp("short") / "ds")
    for clip in synth_dataset.iter_clips():
        if clip.object_name not in ds.objects:
            ds.add_object(clip.object_name, synth_dataset.objects[clip.object_name])
        ds.add_clip(clip.frames(*FRAMES))
    ds.save()
    return ds


def _by_method(rows):
    return {r.method: r for r in rows}


def test_retargeting_another_body_keeps_its_interaction(short_dataset):
    cfg = RetargetConfig(hands="none")
    solo = [e.name for e in short_dataset.clips if e.n_agents == 1]
    # foot skate in mm per stance frame; the synthetic source's feet are still to 0.01 mm, and
    # a tall source on a shorter agent ends some 0.3 mm/frame above direct transfer (whose
    # feet float and so count fewer stance frames)
    _check_against_direct(str(short_dataset.root), solo[:2], cfg, skate_tolerance=0.5)


def _check_against_direct(
    root: str, names: list[str], cfg: RetargetConfig, skate_tolerance: float
) -> None:
    """The acceptance checks: contact error and mesh energy at least halved against direct
    transfer, penetrations and foot skate not higher."""
    rows = []
    for name in names:
        clip, r, failure = retarget_one(root, name, None, cfg, None)
        assert failure is None and clip is not None
        rows += r
    s = summarize(rows)
    direct, ours = s["direct"], s["retargeted"]
    assert ours["contact_error_cm"] <= 0.5 * direct["contact_error_cm"]
    assert ours["mesh_energy"] <= 0.5 * direct["mesh_energy"]
    assert ours["ground_penetration_mm_max"] <= direct["ground_penetration_mm_max"] + 1.0
    assert ours["object_penetration_mm_max"] <= direct["object_penetration_mm_max"] + 1.0
    assert ours["foot_skate_mm"] <= direct["foot_skate_mm"] + skate_tolerance


def test_two_people_are_solved_jointly_and_both_keep_their_contacts(short_dataset):
    pair = next(e.name for e in short_dataset.clips if e.n_agents == 2)
    clip = short_dataset.clip(pair)
    assert clip.agents[0].shape is not None and not np.allclose(clip.agents[0].shape, 0)
    out, rows, failure = retarget_one(
        str(short_dataset.root), pair, None, RetargetConfig(hands="none"), None
    )
    assert failure is None and out.n_agents == 2
    # per person: the contact error falls by at least half against direct transfer
    from sb3_synagent.body.kinematics import Skeleton
    from sb3_synagent.motion.contacts import surface_distances
    from sb3_synagent.retarget.direct import direct_clip

    pts = short_dataset.object_asset(clip.object_name).surface_points
    direct = direct_clip(clip, [Skeleton.from_shape(None, "none")] * 2)
    for i, src in enumerate(clip.agents):
        hands = [src.body_index(h) for h in ("L_Wrist", "R_Wrist")]
        on = src.contact[:, hands] == 1
        assert on.sum() > 40
        d_src = surface_distances(src.body_pos[:, hands], clip.object_pos, clip.object_quat, pts)

        def err(c):
            a = c.agents[i]
            idx = [a.body_index(h) for h in ("L_Wrist", "R_Wrist")]
            d = surface_distances(a.body_pos[:, idx], clip.object_pos, clip.object_quat, pts)
            return np.abs(d - d_src)[on].mean()

        assert err(out) <= 0.5 * err(direct), f"person {i}"


def test_the_result_is_on_the_agents_body_and_the_environment_tracks_it(short_dataset, tmp_path):
    out = tmp_path / "rt"
    name = short_dataset.names()[0]
    report = retarget_dataset(
        short_dataset.root, out, None, RetargetConfig(hands="none"), clips=[name], progress=False
    )
    assert report.written == [name] and not report.failures
    clip = Dataset.load(out).clip(name)
    agent = clip.agents[0]
    assert agent.skeleton == "synagent" and np.allclose(agent.shape, 0)
    assert agent.joint_angles.shape == (clip.n_frames, 21, 3)
    import warnings

    from sb3_synagent.envs import CoopManipulationEnv, EnvConfig

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "direct transfer" warning: the body matches
        env = CoopManipulationEnv(EnvConfig(str(out), n_agents=1, hands="none"))
    env.reset(seed=0, options={"clip": name, "start": 0})
    _, _, factors, _ = env.replay(10)
    assert factors[0]["dev/body_pos"] < 1e-8


def test_a_bad_clip_file_is_reported_and_skipped(short_dataset, tmp_path):
    src = tmp_path / "src"
    ds = Dataset.create(src)
    names = short_dataset.names()[:2]
    for n in names:
        clip = short_dataset.clip(n)
        ds.add_object(clip.object_name, short_dataset.objects[clip.object_name])
        ds.add_clip(clip)
    ds.save()
    (src / "clips" / f"{names[1]}.npz").write_bytes(b"not a zip")
    report = retarget_dataset(
        src, tmp_path / "out", None, RetargetConfig(hands="none"), progress=False
    )
    assert report.written == [names[0]]
    assert report.failures[0][0] == names[1] and names[1] in report.failures[0][1]
    with pytest.raises(ValueError, match="--strict"):
        retarget_dataset(
            src,
            tmp_path / "out2",
            None,
            RetargetConfig(hands="none"),
            strict=True,
            progress=False,
            clips=[names[1]],
        )


def test_non_finite_source_is_refused_with_its_frame(short_dataset):
    clip = short_dataset.clip(short_dataset.names()[0])
    a = clip.agents[0]
    bad_pos = a.body_pos.copy()
    bad_pos[30:, 5] = np.nan  # corrupt source frames (they never pass the importers)
    bad = clip.with_agents([replace(a, body_pos=bad_pos)])
    pts = short_dataset.object_asset(clip.object_name).surface_points
    with pytest.raises(ValueError, match="'body_pos' is not finite .first at frame 30"):
        retarget_clip(bad, pts, None, RetargetConfig(hands="none"))


def test_cli_writes_dataset_report_and_figure(short_dataset, tmp_path, capsys):
    out = tmp_path / "cli"
    name = short_dataset.names()[0]
    rc = main(
        [
            "retarget",
            str(short_dataset.root),
            "--out",
            str(out),
            "--hands",
            "none",
            "--clips",
            name,
            "--smooth",
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "retargeted" in text and "direct" in text
    report = json.loads((out / "retarget_report.json").read_text())
    assert {r["method"] for r in report["clips"]} == {"direct", "retargeted"}
    assert (out / "retarget_compare.png").stat().st_size > 10_000
    assert (
        main(["retarget", str(short_dataset.root), "--out", str(tmp_path / "x"), "--agent", "1,2"])
        == 2
    )


def test_real_omomo_clips_keep_their_interaction(real_dataset, tmp_path):
    """The acceptance checks in small, on real capture (skipped without ../shared)."""
    ds = Dataset.create(tmp_path / "real_short")
    for clip in real_dataset.iter_clips():
        if clip.object_name not in ds.objects:
            import shutil

            shutil.copytree(
                real_dataset.root / "objects" / clip.object_name,
                ds.root / "objects" / clip.object_name,
            )
            ds.add_object(clip.object_name, real_dataset.objects[clip.object_name])
        ds.add_clip(clip.frames(0, 90))
    ds.save()
    _check_against_direct(
        str(ds.root), ds.names(), RetargetConfig(hands="none"), skate_tolerance=0.0
    )


def _tall_short_carry(tmp_path):
    """Six carrying frames of the synthetic tall + short subjects' box carry, and the box's
    surface points."""
    from sb3_synagent.motion.synthetic import synthesize

    ds = synthesize(
        tmp_path / "people", seed=11, solo_per_subject=0, pairs=1, pair_objects=["box_long"],
        routes=["1,0,1,0,1"], branch_speeds=[0.6],
    )  # fmt: skip
    clip = next(ds.iter_clips())
    clip = clip.frames(clip.n_frames // 2, clip.n_frames // 2 + 6)  # carrying
    points = ds.object_asset(clip.object_name).surface_points
    return clip, points


def test_sole_floor_keeps_a_short_subject_s_agent_feet_out_of_the_floor(tmp_path):
    """A synthetic pair carry of a tall and a short subject: solved with only the joints kept
    above the floor, the short one's agent sinks its foot boxes several centimetres into the
    floor and the tall one's never puts a sole on it (the mesh keeps each source's pelvis
    height); with ``sole_floor`` each foot joint keeps its flat sole's height above the
    source's lift (the template's foot boxes: ankle 7.5 cm, toe 2 cm above their bottom)
    and both agents' lowest soles are within 2 cm of the floor."""
    from sb3_synagent.body.geoms import sole_heights
    from sb3_synagent.retarget.report import sole_lowest

    assert sole_heights(None) == pytest.approx(
        {"L_Ankle": 0.075, "R_Ankle": 0.075, "L_Toe": 0.02, "R_Toe": 0.02}
    )
    clip, points = _tall_short_carry(tmp_path)

    def lowest(sole_floor: bool) -> list[float]:
        config = RetargetConfig(hands="none", sole_floor=sole_floor)
        out = retarget_clip(clip, points, None, config).clip
        assert out.meta["retarget"]["sole_floor"] is sole_floor
        return [sole_lowest(a) for a in out.agents]

    before, after = lowest(False), lowest(True)
    assert before[1] < -0.05 and before[0] > 0.02  # short: in the floor; tall: above it
    assert max(abs(h) for h in after) < 0.02


def test_leg_ratio_of_a_scaled_template_is_its_inverse_scale():
    """The template's own T-pose shrunk to 80 %: the agent's legs are 1 / 0.8 of its."""
    from sb3_synagent.body.kinematics import Skeleton
    from sb3_synagent.retarget.pipeline import _leg_ratio, body_names

    names = body_names("none")
    pos = Skeleton.from_shape(None, "none").tpose_positions()[None] * 0.8
    assert _leg_ratio(np.zeros(10), pos, "none", names) == pytest.approx(1.25, rel=1e-12)


def test_scale_heights_stands_a_short_subject_s_agent_up(tmp_path):
    """The tall + short carry of the sole-floor test: the mesh keeps each source's pelvis
    height, so the short subject's agent walks crouched (its pelvis 12 cm under the tall
    one's); built on the heights scaled to the agent's legs, both stand within 3 cm of each
    other and the touching hands stay within 3 cm (height) of the source's places on the box
    (the contact term holds the unscaled hands, at least at weight 1,000: at the default 100
    the short one's rose 10 cm)."""
    clip, points = _tall_short_carry(tmp_path)
    wrists = [clip.agents[0].body_index(n) for n in ("L_Wrist", "R_Wrist")]

    def solve(scale: bool) -> tuple[list[float], float]:
        config = RetargetConfig(hands="none", sole_floor=True, scale_heights=scale)
        out = retarget_clip(clip, points, None, config).clip
        assert out.meta["retarget"]["scale_heights"] is scale
        pelvis = [float(a.body_pos[:, 0, 2].mean()) for a in out.agents]
        hands = max(
            float(
                np.abs(o.body_pos[:, o.body_index(n), 2] - s.body_pos[:, s.body_index(n), 2]).max()
            )
            for o, s in zip(out.agents, clip.agents)
            for n in ("L_Wrist", "R_Wrist")
        )
        return pelvis, hands

    (tall0, short0), _ = solve(False)
    (tall1, short1), hands = solve(True)
    assert all(clip.agents[i].contact[:, wrists].all() for i in range(2))  # touching throughout
    assert tall0 - short0 > 0.1
    assert abs(tall1 - short1) < 0.03 and short1 > short0 + 0.06
    assert hands < 0.03

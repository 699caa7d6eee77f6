import numpy as np
import pytest

from sb3_synagent.body.kinematics import Skeleton
from sb3_synagent.body.skeleton import HAND_BODIES
from sb3_synagent.common.rotations import euler_xyz_to_matrix, quat_to_matrix
from sb3_synagent.motion.quality import clip_quality, summarize
from sb3_synagent.motion.synthetic import SUBJECT_SHAPES, make_clip, synthesize


def test_same_seed_same_clip_other_seed_other_clip():
    a = make_clip("c", "woodchair", [SUBJECT_SHAPES["subj_tall"]], seed=5)
    b = make_clip("c", "woodchair", [SUBJECT_SHAPES["subj_tall"]], seed=5)
    c = make_clip("c", "woodchair", [SUBJECT_SHAPES["subj_tall"]], seed=6)
    np.testing.assert_array_equal(a.agents[0].body_pos, b.agents[0].body_pos)
    assert a.n_frames != c.n_frames or not np.allclose(a.object_pos, c.object_pos)


def test_five_distinct_subject_shapes():
    shapes = np.array(list(SUBJECT_SHAPES.values()))
    assert len(shapes) >= 5
    dists = np.linalg.norm(shapes[:, None] - shapes[None], axis=-1)
    assert dists[~np.eye(len(shapes), dtype=bool)].min() > 1.0


def test_clip_belongs_to_the_body_it_was_made_for():
    shape = np.array([1.0, 0.5, 0, -1, 0.5, 0, 0, 0, 0, 0])
    clip = make_clip("c", "stool", [shape], seed=1)
    a = clip.agents[0]
    np.testing.assert_array_equal(a.shape, shape)
    skel = Skeleton.from_shape(shape, "full")
    pos, rot = skel.forward_angles(a.root_pos, a.root_quat, a.joint_angles)
    # exact away from gimbal lock; within 3 degrees per joint near it (hips in deep squats)
    local_err = np.degrees(
        np.arccos(
            np.clip(
                (
                    np.trace(
                        np.swapaxes(euler_xyz_to_matrix(a.joint_angles), -1, -2)
                        @ skel.local_from_world(quat_to_matrix(a.body_quat)),
                        axis1=-2,
                        axis2=-1,
                    )
                    - 1
                )
                / 2,
                -1,
                1,
            )
        )
    )
    assert local_err.max() < 3.0 and np.median(local_err) < 1e-3
    err = np.linalg.norm(pos - a.body_pos, axis=-1)
    assert np.median(err) < 1e-5 and err.max() < 0.08


@pytest.mark.parametrize(
    "obj,n", [("box_medium", 1), ("monitor", 1), ("table_large", 2), ("box_long", 2)]
)
def test_plausible_enough_to_imitate(obj, n):
    shapes = [SUBJECT_SHAPES["subj_short"], SUBJECT_SHAPES["subj_tall"]][:n]
    clip = make_clip("c", obj, shapes, seed=2)
    from sb3_synagent.objects import make_object

    q = clip_quality(clip, make_object(obj).surface_points)
    assert q.foot_skate_mm < 1.0  # feet still during stance
    assert q.ground_penetration_mm == 0.0
    assert q.hand_gap_cm < 6.5  # wrist joints just off the surface the palms rest on
    assert q.object_floating_pct < 2.0 and q.object_penetration_mm < 1.0
    lifted = clip.object_pos[:, 2] - clip.object_pos[0, 2]
    assert lifted.max() > 0.3 and abs(lifted[-1]) < 1e-6  # lifted, then put back down
    for a in clip.agents:  # whenever the object is off the floor, both hands hold it
        hands = [a.body_index(h) for h in HAND_BODIES]
        assert (a.contact[lifted > 0.05][:, hands] == 1).all()


def test_out_of_reach_objects_are_refused_not_faked():
    from sb3_synagent.motion.synthetic.scenes import ScriptError

    with pytest.raises(ScriptError, match="out of reach|beyond reach"):
        make_clip("c", "box_flat", [SUBJECT_SHAPES["subj_short"]], seed=2)


def test_dataset_has_solo_and_pair_clips_on_every_subject(tmp_path):
    ds = synthesize(tmp_path / "d", seed=0, solo_per_subject=1, pairs=2)
    subsets = ds.subsets()
    assert all(s in subsets for s in SUBJECT_SHAPES)
    assert {e.n_agents for e in ds.clips} == {1, 2}
    rows = [clip_quality(c, ds.object_asset(c.object_name).surface_points) for c in ds.iter_clips()]
    s = summarize(rows)
    assert s["foot_skate_mm"] < 1.0 and s["ground_penetration_mm_max"] == 0.0


def test_agent_subject_uses_the_agent_shape(tmp_path):
    shape = [0.5] * 10
    ds = synthesize(
        tmp_path / "d", subjects=["agent"], solo_per_subject=1, pairs=0, agent_shape=shape
    )
    (clip,) = list(ds.iter_clips())
    np.testing.assert_allclose(clip.agents[0].shape, shape)
    with pytest.raises(KeyError, match="unknown subject"):
        synthesize(tmp_path / "e", subjects=["nobody"])


def test_centre_of_mass_over_the_feet_whenever_both_stand():
    """Static balance: with both feet down, the whole-body COM (MuJoCo's, from the humanoid's
    geom masses) lies inside the feet's support polygon."""
    import mujoco
    from scipy.spatial import Delaunay

    from sb3_synagent.body import HumanoidConfig, humanoid_model_xml
    from sb3_synagent.body.skeleton import BODY_NAMES_NO_HANDS

    shape = SUBJECT_SHAPES["subj_stocky"]
    clip = make_clip("c", "box_medium", [shape], seed=4)
    a = clip.agents[0]
    m = mujoco.MjModel.from_xml_string(humanoid_model_xml(HumanoidConfig("none", shape)))
    d = mujoco.MjData(m)
    sel = [a.body_index(n) for n in BODY_NAMES_NO_HANDS]
    ang = a.joint_angles[:, [i - 1 for i in sel[1:]]].reshape(clip.n_frames, -1)
    feet = [a.body_index(n) for n in ("L_Ankle", "R_Ankle", "L_Toe", "R_Toe")]
    still = np.r_[
        False, (np.linalg.norm(np.diff(a.body_pos[:, feet], axis=0), axis=-1) < 1e-6).all(axis=1)
    ]
    sole = [m.geom(f"{b}_geom0").id for b in ("L_Ankle", "R_Ankle", "L_Toe", "R_Toe")]
    checked = 0
    for t in np.flatnonzero(still)[::5]:
        d.qpos[:3], d.qpos[3:7], d.qpos[7:] = a.body_pos[t, 0], a.body_quat[t, 0], ang[t]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        corners = []
        for g in sole:
            half = m.geom_size[g]
            for sx in (-1, 1):
                for sy in (-1, 1):
                    corners.append(
                        d.geom_xpos[g]
                        + d.geom_xmat[g].reshape(3, 3) @ (half * np.array([sx, sy, -1]))
                    )
        hull = Delaunay(np.array(corners)[:, :2])
        assert hull.find_simplex(d.subtree_com[1][:2]) >= 0, f"COM off the feet at frame {t}"
        checked += 1
    assert checked > 20


def test_dataset_records_how_it_was_made(synth_dataset):
    from sb3_synagent import __version__
    from sb3_synagent.motion import Dataset

    made = Dataset.load(synth_dataset.root).created_by
    assert made["version"] == __version__ and made["seed"] == 3
    assert "git_revision" in made and made["command"] and made["created"]
    assert made["subjects"].keys() == {"subj_tall", "subj_stocky"}


def _yaw(quat: np.ndarray) -> np.ndarray:
    m = quat_to_matrix(quat)
    return np.unwrap(np.arctan2(m[..., 1, 0], m[..., 0, 0]))


def test_branches_share_the_start_and_turn_the_carry_by_their_angle():
    shapes = [SUBJECT_SHAPES["subj_tall"], SUBJECT_SHAPES["subj_stocky"]]
    straight = make_clip("s", "box_long", shapes, seed=3, turn=0.0)
    left = make_clip("l", "box_long", shapes, seed=3, turn=1.0)
    n = min(straight.n_frames, left.n_frames)
    moved = np.linalg.norm(left.object_pos[:n] - straight.object_pos[:n], axis=1) > 1e-9
    first = int(np.argmax(moved))
    assert 0 < first < n - 30  # the same walk, reach and lift, then other routes
    for a, b in zip(straight.agents, left.agents):
        # (the gait's smoothing reaches a few frames back: a micron at most)
        np.testing.assert_allclose(a.body_pos[:first], b.body_pos[:first], atol=1e-5)
    # the carry rotates the held box by the turn: 1 rad to the left, none when straight
    assert _yaw(left.object_quat)[-1] - _yaw(left.object_quat)[0] == pytest.approx(1.0, abs=0.05)
    assert abs(_yaw(straight.object_quat)[-1] - _yaw(straight.object_quat)[0]) < 0.05
    assert left.meta["turn"] == 1.0
    drawn = make_clip("d", "box_long", shapes, seed=3)
    assert "turn" not in drawn.meta


def _branched(tmp_path, **branching):
    """One long-box pair of the agent's shape, branched."""
    return synthesize(
        tmp_path / "d",
        subjects=["agent"],
        solo_per_subject=0,
        pairs=1,
        pair_objects=["box_long"],
        **branching,
    )


def test_dataset_branches_are_named_by_turn_and_checked(tmp_path):
    ds = _branched(tmp_path, branches=[-40, 0, 40])
    names = [f"pair_agent_agent_box_long_000_turn{t}" for t in ("-040", "+000", "+040")]
    assert ds.names() == names
    first = [c.object_pos[0] for c in ds.iter_clips()]
    np.testing.assert_array_equal(first[0], first[2])
    with pytest.raises(ValueError, match="distinct"):
        synthesize(tmp_path / "e", pairs=1, branches=[10, 10])
    with pytest.raises(ValueError, match="of one name"):
        synthesize(tmp_path / "e", pairs=1, branches=[10.2, 10.4])
    with pytest.raises(ValueError, match="positive"):
        synthesize(tmp_path / "e", pairs=1, branch_speeds=[0.5, -0.5])
    with pytest.raises(KeyError, match="two-person carry object"):
        synthesize(tmp_path / "f", pairs=1, pair_objects=["box_lnog"])


def test_branch_speeds_walk_the_carry_at_their_speed(tmp_path):
    ds = _branched(tmp_path, branches=[0], branch_speeds=[0.5, 1.0])
    slow, fast = (ds.clip(f"pair_agent_agent_box_long_000_turn+000_v{v}") for v in ("050", "100"))
    assert fast.meta["carry_speed"] == 1.0
    # the carry walks its length L minimum-jerk in L / v * 1.6 + 0.4 s: top speed 1.875 L / that
    for clip, v in ((slow, 0.5), (fast, 1.0)):
        step = np.linalg.norm(np.diff(clip.object_pos[:, :2], axis=0), axis=1)
        length = step.sum()
        top = 1.875 * length / (length / v * 1.6 + 0.4)
        assert step.max() * clip.fps == pytest.approx(top, rel=0.02)
    np.testing.assert_array_equal(slow.object_pos[0], fast.object_pos[0])


def test_a_backward_solo_carry_walks_away_from_the_object_it_holds(tmp_path):
    ds = synthesize(
        tmp_path / "b",
        subjects=["agent"],
        solo_per_subject=1,
        pairs=0,
        solo_objects=["box_medium"],
        seed=1,
        solo_backward=True,
    )
    (name,) = ds.names()
    assert name == "agent_box_medium_back_000"
    assert ds.created_by["solo_backward"] is True
    clip = ds.clip(name)
    assert clip.meta["backward"] is True
    forward = make_clip("f", "box_medium", [np.zeros(10)], seed=clip.meta["seed"])
    for c, sign in ((clip, -1.0), (forward, 1.0)):
        a = c.agents[0]
        heading = quat_to_matrix(a.root_quat)[:, :2, 0]
        vel = np.gradient(a.root_pos[:, :2], axis=0) * c.fps
        speed = np.linalg.norm(vel, axis=1)
        held = (c.object_pos[:, 2] > c.object_pos[0, 2] + 0.1) & (speed > 0.3)
        assert held.sum() > 20  # the carry itself: the object up, the person walking
        along = np.sum(vel * heading, axis=1)[held] / speed[held]
        assert np.all(sign * along > 0.9)  # backwards while carrying, or forwards
        ahead = np.sum((c.object_pos[:, :2] - a.root_pos[:, :2]) * heading, axis=1)[held]
        assert np.all(ahead > 0.2)  # the object stays in front either way
    with pytest.raises(ValueError, match="solo"):
        make_clip("p", "box_long", [np.zeros(10)] * 2, seed=1, backward=True)


def test_a_route_by_hand():
    from sb3_synagent.motion.synthetic.scenes import Route

    left = Route.parse("1,90,1,1")
    pts = left.polyline(np.zeros(2), 0.0)
    np.testing.assert_allclose(pts[0], [0, 0])
    np.testing.assert_allclose(pts[-1], [2, 2], atol=1e-9)  # (1, 0), arc about (1, 1), up 1
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert steps.max() <= 0.0101 and steps.sum() == pytest.approx(2 + np.pi / 2, rel=1e-4)
    assert left.length == pytest.approx(2 + np.pi / 2)
    right = Route.parse("1,-90,1,1,0.5").polyline(np.array([1.0, 1.0]), np.pi / 2)
    np.testing.assert_allclose(right[-1], [3, 3], atol=1e-9)  # north 1, right onto east, 1
    assert Route.parse("1.5,90,1.0,1.0,1.0").suffix() == "_s150t+090r100s100h10"
    for bad, why in [("1,90,1", "IN,TURN"), ("1,nan,1,1", "finite"), ("1,90,0,1", "radius"),
                     ("1,270,1,1", "180"), ("0.1,0,1,0.1", "at least 0.3 m")]:  # fmt: skip
        with pytest.raises(ValueError, match=why):
            Route.parse(bad)


def test_the_trapezoid_pace_by_hand():
    """1.5 m at 0.6 m/s, 0.27 m/s^2: 2.222 s up over 0.667 m, 0.278 s on, 2.222 s down; 0.5 m
    never reaches 0.6 m/s: a peak of sqrt(0.27 * 0.5) = 0.367 m/s at 1.361 s."""
    from sb3_synagent.motion.synthetic.scenes import trapezoid

    fps = 30.0
    s = trapezoid(1.5, 0.6, 0.27, fps)
    assert len(s) == int(np.ceil((2 * 0.6 / 0.27 + (1.5 - 0.6**2 / 0.27) / 0.6) * fps)) + 1
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.5) and np.all(np.diff(s) >= 0)
    assert s[30] == pytest.approx(0.5 * 0.27 * 1.0**2)  # 1 s in: still speeding up
    assert s[75] == pytest.approx(0.6**2 / 0.27 / 2 + 0.6 * (2.5 - 0.6 / 0.27))  # cruising
    v = np.diff(s) * fps
    assert v.max() == pytest.approx(0.6, abs=0.005) and v[-1] < 0.01  # at rest at the end
    short = trapezoid(0.5, 0.6, 0.27, fps)
    peak = np.sqrt(0.27 * 0.5)
    assert (np.diff(short) * fps).max() == pytest.approx(peak, abs=0.005)
    assert len(short) == int(np.ceil(2 * peak / 0.27 * fps)) + 1 and short[-1] == 0.5
    np.testing.assert_array_equal(trapezoid(0.0, 0.6, 0.27, fps), [0.0])  # nowhere to go


def test_a_paced_route_walks_the_trapezoid():
    from sb3_synagent.motion.synthetic.scenes import Route, walk

    paced = Route.parse("1.5,0,1,0,1,0.27")
    assert paced.accel == 0.27 and paced.spec() == "1.5,0,1,0,1,0.27"
    assert paced.suffix() == "_s150t+000r100s000h10a027"
    assert Route.parse("1.5,0,1,0,1").suffix() == "_s150t+000r100s000h10"  # names unchanged
    xy, _ = walk(paced.polyline(np.zeros(2), 0.0), 0.6, 30.0, paced.accel)
    np.testing.assert_allclose(xy[[30, -1], 0], [0.135, 1.5], atol=1e-6)
    with pytest.raises(ValueError, match="ACCEL"):
        Route.parse("1.5,0,1,0,1,-1")
    with pytest.raises(ValueError, match="7 numbers"):
        Route.parse("1.5,0,1,0,1,0.2,3")


def test_a_paced_route_clip_carries_at_that_pace(tmp_path):
    ds = _branched(tmp_path, routes=["1.0,0,1,0,0.5,0.27"], branch_speeds=[0.6])
    clip = ds.clip(ds.names()[0])
    assert clip.name.endswith("_s100t+000r100s000h05a027_v060")
    assert clip.meta["route"] == "1,0,1,0,0.5,0.27"
    z = clip.object_pos[:, 2]
    carried = np.flatnonzero(z > z.max() - 1e-6)
    v = np.linalg.norm(np.diff(clip.object_pos[carried, :2], axis=0), axis=1) * clip.fps
    assert v.max() == pytest.approx(np.sqrt(0.27 * 1.0), abs=0.01)  # 1 m: a triangle's peak
    assert v[:15].max() < 0.27 * 0.5 + 0.01  # from rest at 0.27 m/s^2


def test_routes_carry_their_path_then_hold_the_object_still(tmp_path):
    """Each route's clip: the same start, then the object carried along the route (its end
    where the route says, turned by its turn) and held still before it is put down."""
    routes = ["1.0,90,1.0,1.0,1.0", "1.0,-90,1.0,1.0,1.0", "2.0,0,1.0,0.0,0.5"]
    ds = _branched(tmp_path, routes=routes, branch_speeds=[0.6])
    left, right, straight = (ds.clip(n) for n in ds.names())
    assert left.name.endswith("_s100t+090r100s100h10_v060") and left.meta["route"] == "1,90,1,1,1"
    np.testing.assert_array_equal(left.object_pos[0], right.object_pos[0])
    for clip, want, turn, hold in ((left, 2**1.5, 90, 1.0), (right, 2**1.5, -90, 1.0),
                                   (straight, 2.0, 0, 0.5)):  # fmt: skip
        z = clip.object_pos[:, 2]
        carried = np.flatnonzero(z > z.max() - 1e-6)  # at carry height: lifted, carried, held
        a, b = carried[0], carried[-1]
        assert np.linalg.norm(clip.object_pos[b, :2] - clip.object_pos[a, :2]) == pytest.approx(
            want, abs=0.02
        )
        yaw = _yaw(clip.object_quat)
        assert np.degrees(yaw[b] - yaw[a]) == pytest.approx(turn, abs=1.0)
        still = np.linalg.norm(np.diff(clip.object_pos[a : b + 1], axis=0), axis=1) < 1e-9
        held = len(still) - np.flatnonzero(~still)[-1] - 1  # still frames before the put-down
        assert held >= round(hold * clip.fps) - 1
    with pytest.raises(ValueError, match="routes and branches"):
        synthesize(tmp_path / "e", pairs=1, routes=routes, branches=[0])
    with pytest.raises(ValueError, match="distinct"):
        synthesize(tmp_path / "e", pairs=1, routes=[routes[0], routes[0]])

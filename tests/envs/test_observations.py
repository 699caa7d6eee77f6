"""Observation terms: the compiled pass against plain numpy, and the frame they live in."""

import numpy as np
import pytest

from sb3_synagent.common.rotations import axis_angle_to_quat, quat_mul, quat_rotate, quat_to_matrix
from sb3_synagent.envs.terms import observations as ob

N, B, T = 2, 4, 3
G = ob.N_GOAL_POINTS


def _unit(q):
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _context(rng, turn=0.0, shift=np.zeros(3)):
    """A random scene (state, reference, trajectory), turned about z by ``turn`` and moved
    by ``shift`` (horizontal)."""
    spin = axis_angle_to_quat(np.array([0.0, 0.0, turn]))
    place = lambda p: quat_rotate(spin, p) + shift  # noqa: E731
    vec = lambda v: quat_rotate(spin, v)  # noqa: E731
    rot = lambda q: quat_mul(np.broadcast_to(spin, q.shape), q)  # noqa: E731
    r = lambda *s: rng.normal(size=s)  # noqa: E731
    return ob.ObsContext(
        place(r(N, B, 3)),
        rot(_unit(r(N, B, 4))),
        vec(r(N, B, 3)),
        vec(r(N, B, 3)),
        (rng.random((N, B)) > 0.5).astype(float),
        place(r(3)),
        rot(_unit(r(4))),
        vec(r(3)),
        vec(r(3)),
        vec(0.3 * r(N, B, 3)),
        ref_body_pos=place(r(N, B, 3)),
        ref_object_pos=place(r(3)),
        ref_ig=vec(0.3 * r(N, B, 3)),
        next_body_pos=place(r(N, B, 3)),
        next_body_quat=rot(_unit(r(N, B, 4))),
        next_object_pos=place(r(3)),
        next_object_quat=rot(_unit(r(4))),
        next_ig=vec(0.3 * r(N, B, 3)),
        traj=place(r(T, 3)),
        goal_points=place(r(N, G, 3)),
    )


def _frame(ctx):
    """Plain numpy heading frame: origin on the ground under the root, R_z(heading)."""
    fwd = quat_rotate(ctx.body_quat[:, 0], np.array([1.0, 0, 0]))
    h = np.arctan2(fwd[:, 1], fwd[:, 0])
    yaw = quat_to_matrix(axis_angle_to_quat(np.stack([0 * h, 0 * h, h], 1)))  # (N, 3, 3)
    origin = ctx.body_pos[:, 0] * [1, 1, 0]
    return origin, yaw


def _numpy_terms(ctx):
    o, Y = _frame(ctx)
    Yt = np.transpose(Y, (0, 2, 1))
    loc = lambda v: np.einsum("nij,n...j->n...i", Yt, v)  # noqa: E731
    pts = lambda p: loc(p - o[:, None])  # noqa: E731 - (N, K, 3)

    def enc(g):
        norm = np.linalg.norm(g, axis=-1, keepdims=True)
        return g * np.exp(-ob.IG_DECAY * norm) / norm

    cols = lambda m: np.swapaxes(m[..., :2], -1, -2).reshape(N, -1)  # noqa: E731
    M, Mn = quat_to_matrix(ctx.body_quat), quat_to_matrix(ctx.next_body_quat)
    Om, On = quat_to_matrix(ctx.object_quat), quat_to_matrix(ctx.next_object_quat)
    rel = np.einsum("nij,nbjk,nblk,nlm->nbim", Yt, Mn, M, Y)  # Y^T Mn M^T Y
    orel = np.einsum("nij,jk,lk,nlm->nim", Yt, On, Om, Y)
    flat = lambda a: a.reshape(N, -1)  # noqa: E731
    return {
        "body_pos": flat(pts(ctx.body_pos)),
        "body_rot": cols(np.einsum("nij,nbjk->nbik", Yt, M)),
        "body_vel": flat(loc(ctx.body_linvel)),
        "body_angvel": flat(loc(ctx.body_angvel)),
        "contact": ctx.contact,
        "object": np.concatenate(
            [
                pts(ctx.object_pos[None, None])[:, 0],
                cols(np.einsum("nij,jk->nik", Yt, Om)),
                loc(np.broadcast_to(ctx.object_linvel, (N, 3))),
                loc(np.broadcast_to(ctx.object_angvel, (N, 3))),
            ],
            1,
        ),
        "ig": flat(loc(enc(ctx.ig))),
        "ref_body_pos": flat(pts(ctx.next_body_pos)),
        "ref_body_rot": cols(rel),
        "ref_object": np.concatenate([pts(ctx.next_object_pos[None, None])[:, 0], cols(orel)], 1),
        "ref_ig": flat(loc(enc(ctx.next_ig))),
        "dev_body_pos": flat(loc(ctx.body_pos - ctx.ref_body_pos)),
        "dev_object": loc(np.broadcast_to(ctx.object_pos - ctx.ref_object_pos, (N, 3))),
        "dev_ig": flat(loc(ctx.ig - ctx.ref_ig)),
        "trajectory": flat(pts(np.broadcast_to(ctx.traj, (N, T, 3)))),
        "goal_points": flat(pts(ctx.goal_points)),
    }


def test_every_term_matches_plain_numpy():
    ctx = _context(np.random.default_rng(0))
    expected = _numpy_terms(ctx)
    assert set(expected) == set(ob.OBSERVATION_TERMS)
    for name, want in expected.items():
        got = ob.compose(ctx, (name,), np.float64)
        assert got.shape == (N, ob.OBSERVATION_TERMS[name].width(B, T)), name
        np.testing.assert_allclose(got, want, atol=1e-12, err_msg=name)


def test_composition_is_the_named_blocks_side_by_side_in_order():
    ctx = _context(np.random.default_rng(1))
    names = ("trajectory", "contact", "ref_object", "body_pos")
    expected = _numpy_terms(ctx)
    got = ob.compose(ctx, names)
    assert got.dtype == np.float32
    np.testing.assert_allclose(
        got, np.concatenate([expected[n] for n in names], 1), rtol=1e-6, atol=1e-6
    )


@pytest.mark.parametrize("names", [ob.IMITATION_OBS, ob.TRAJECTORY_OBS, ob.GOAL_OBS])
def test_observation_does_not_change_when_the_scene_turns_and_moves(names):
    a = ob.compose(_context(np.random.default_rng(2)), names, np.float64)
    b = ob.compose(
        _context(np.random.default_rng(2), turn=2.1, shift=np.array([3.0, -1, 0])),
        names,
        np.float64,
    )
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_bad_term_names_and_missing_reference_are_explained():
    ctx = _context(np.random.default_rng(3))
    with pytest.raises(KeyError, match="unknown observation term 'body_posx'"):
        ob.compose(ctx, ("body_posx",))
    ctx.next_body_pos = None
    with pytest.raises(ValueError, match="need 'next_body_pos'"):
        ob.compose(ctx, ob.IMITATION_OBS)

"""Interact Mesh energies against hand-worked values."""

import numpy as np
import pytest

from sb3_synagent.retarget.mesh import build_mesh, farthest_points

TET = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]])  # one frame, one tetrahedron
MOVABLE = np.array([True, False, False, False])
D = np.array([0.1, -0.2, 0.05])


def _moved():
    out = TET.copy()
    out[0, 0] += D
    return out


def test_edge_form_hand_worked():
    mesh = build_mesh(TET, MOVABLE, "edges")
    assert mesh.n_rows == 3  # the three edges of the movable vertex; fixed-fixed ones dropped
    e = mesh.frame_energy(TET, _moved(), 1)
    assert e[0] == pytest.approx(3 * (D**2).sum())


def test_laplacian_form_hand_worked():
    mesh = build_mesh(TET, MOVABLE, "laplacian", "uniform")
    # the moved vertex's coordinate changes by d, each fixed neighbour's by -d/3
    e = mesh.frame_energy(TET, _moved(), 1)
    assert e[0] == pytest.approx((1 + 3 / 9) * (D**2).sum())
    idw = build_mesh(TET, MOVABLE, "laplacian", "inverse_distance")
    assert idw.frame_energy(TET, _moved(), 1)[0] > 0


@pytest.mark.parametrize("form", ["edges", "laplacian"])
def test_energy_is_zero_for_the_source_and_for_a_shift_of_everything(form):
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(3, 30, 3))
    movable = np.arange(30) < 20
    mesh = build_mesh(pts, movable, form)
    assert np.allclose(mesh.frame_energy(pts, pts, 3), 0)
    assert np.allclose(mesh.frame_energy(pts, pts + [1.0, 2.0, 3.0], 3), 0, atol=1e-18)
    moved = pts.copy()
    moved[:, :20] += 0.1
    assert (mesh.frame_energy(pts, moved, 3) > 0).all()


def test_farthest_points_spread_and_are_deterministic():
    rng = np.random.default_rng(2)
    pts = rng.normal(size=(500, 3))
    a, b = farthest_points(pts, 20), farthest_points(pts, 20)
    np.testing.assert_array_equal(a, b)
    assert len(set(a.tolist())) == 20
    chosen = pts[a]
    gaps = np.linalg.norm(chosen[:, None] - chosen[None], axis=-1) + 10 * np.eye(20)
    assert (
        gaps.min()
        > np.linalg.norm(pts[:20, None] - pts[None, :20], axis=-1)[~np.eye(20, dtype=bool)].min()
    )

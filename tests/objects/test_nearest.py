import numpy as np
import pytest

from sb3_synagent.common.rotations import quat_to_matrix
from sb3_synagent.objects.nearest import SurfaceIndex


@pytest.mark.parametrize("leaf", [1, 7, 32, 5000])
def test_query_is_the_exact_nearest_point(leaf):
    rng = np.random.default_rng(0)
    points = rng.normal(size=(700, 3)) * [0.4, 0.2, 0.1]
    q = rng.normal(size=(300, 3))
    dist, idx = SurfaceIndex(points, leaf=leaf).query(q)
    brute = np.linalg.norm(q[:, None] - points[None], axis=2)
    np.testing.assert_array_equal(idx, brute.argmin(1))
    np.testing.assert_allclose(dist, brute.min(1), atol=1e-12)


def test_gaps_are_world_vectors_to_the_nearest_point_of_the_posed_object():
    # a unit-square corner set, turned 90 degrees about z and moved: hand-worked answer
    points = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    index = SurfaceIndex(points, leaf=2)
    mat = quat_to_matrix(np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]))
    opos = np.array([5.0, 0, 0])
    # object point (1, 0, 0) sits at world (5, 1, 0); a body at (5.1, 1.2, 0.3) is nearest it
    body = np.array([[[5.1, 1.2, 0.3]], [[3.8, 0.0, 0.0]]])
    gaps, dist = index.gaps(body, opos, mat)
    np.testing.assert_allclose(gaps[0, 0], [-0.1, -0.2, -0.3], atol=1e-12)
    np.testing.assert_allclose(gaps[1, 0], [0.2, 0.0, 0.0], atol=1e-12)  # (0, 1, 0) at (4, 0, 0)
    np.testing.assert_allclose(dist, np.linalg.norm(gaps, axis=2))


def test_bad_points_are_refused():
    with pytest.raises(ValueError, match=r"\(P, 3\)"):
        SurfaceIndex(np.zeros((4, 2)))

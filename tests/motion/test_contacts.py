import numpy as np

from sb3_synagent.common.rotations import axis_angle_to_quat
from sb3_synagent.motion.contacts import labels_from_distance, surface_distances


def test_labels_follow_the_papers_thresholds():
    d = np.array([[0.0, 0.069, 0.07, 0.15, 0.2, 0.21, 3.0]])
    np.testing.assert_array_equal(labels_from_distance(d), [[1, 1, 0, 0, 0, -1, -1]])


def test_distances_are_taken_in_the_object_frame():
    points = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])  # object frame
    q = axis_angle_to_quat(np.array([0.0, 0.0, np.pi / 2]))  # x -> y
    obj_pos = np.array([[0.0, 0.0, 1.0]])
    body = np.array([[[0.0, 1.1, 1.0], [0.0, 0.0, 1.0]]])  # near the turned +x point; centre
    d = surface_distances(body, obj_pos, q[None], points)
    np.testing.assert_allclose(d, [[0.1, 1.0]], atol=1e-12)

"""The one roll-pitch-yaw convention, behind URDF origins and MMM root rotations."""

import numpy as np
from scipy.spatial.transform import Rotation

from geodesic_transfer.motion.types import root_angles_to_matrix
from geodesic_transfer.robot.urdf import rpy_to_matrix
from geodesic_transfer.rotations import rpy_matrices


def test_rpy_is_extrinsic_xyz_and_both_readers_use_it():
    angles = np.random.default_rng(0).uniform(-np.pi, np.pi, (4, 5, 3))
    expected = Rotation.from_euler("xyz", angles.reshape(-1, 3)).as_matrix().reshape(4, 5, 3, 3)
    assert np.abs(rpy_matrices(angles) - expected).max() < 1e-14
    assert np.abs(root_angles_to_matrix(angles) - expected).max() < 1e-14
    assert np.abs(rpy_to_matrix(*angles[1, 2]) - expected[1, 2]).max() < 1e-14
    # yaw 90 deg maps x to y
    assert np.allclose(rpy_to_matrix(0.0, 0.0, np.pi / 2) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])

"""Tests of the options' TCP log (hybrid_env.options.log): the quaternions converted in one
batch when read are those of one conversion per sample, to the bit."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from hybrid_env.options.log import TrajectoryLog
from skills import spatial


def test_quaternions_read_in_batches_equal_one_conversion_per_sample() -> None:
    matrices = Rotation.random(40, random_state=3).as_matrix()
    log = TrajectoryLog()
    for i, matrix in enumerate(matrices[:25]):
        log.sample(np.full(3, float(i)), matrix.reshape(9), "dmp")
    first = [q.copy() for q in log.quaternions]
    for i, matrix in enumerate(matrices[25:]):
        log.sample(np.full(3, 25.0 + i), matrix, "plan")
    expected = np.array([spatial.from_matrix(matrix) for matrix in matrices])
    np.testing.assert_array_equal(np.array(log.quaternions), expected)
    np.testing.assert_array_equal(np.array(first), expected[:25])
    assert len(log.positions) == len(log.kinds) == 40 and log.kinds[-1] == "plan"
    assert all(q[0] >= 0.0 for q in log.quaternions)


def test_a_sample_copies_what_it_is_given() -> None:
    position, matrix = np.zeros(3), np.eye(3).reshape(9)
    log = TrajectoryLog()
    log.sample(position, matrix, "move")
    position[:] = 1.0
    matrix[:] = Rotation.from_rotvec([0.0, 0.0, 1.0]).as_matrix().reshape(9)
    np.testing.assert_array_equal(log.positions[0], np.zeros(3))
    np.testing.assert_array_equal(log.quaternions[0], [1.0, 0.0, 0.0, 0.0])

"""The answer's matrix handed to the ROS message without a copy when it is a whole
``array.array('d')`` (fpga_sim.engine_format.result_matrix), copied otherwise."""

import array

import numpy as np

from cov_accel_node.conversions import as_numpy, backing_array, to_float64_array
from fpga_sim import engine_format as fmt


def test_result_matrix_is_handed_on_without_a_copy():
    P = np.arange(169.0).reshape(13, 13)
    out = fmt.result_matrix(P, 2)
    assert out.shape == (25, 25) and np.array_equal(out[:13, :13], P)
    assert not out[13:].any() and not out[:13, 13:].any()
    buffer = to_float64_array(out)
    assert backing_array(out) is buffer and isinstance(buffer, array.array)
    out[20, 3] = 7.5  # the same memory
    assert buffer[20 * 25 + 3] == 7.5
    assert np.shares_memory(as_numpy(buffer), out)


def test_anything_else_is_copied():
    whole = np.frombuffer(array.array("d", [1.0, 2.0, 3.0, 4.0]), dtype=np.float64)
    part = whole[1:]  # a view of part of an array.array
    transposed = whole.reshape(2, 2).T  # not C order
    plain = np.ones((3, 3))
    for values in (part, transposed, plain, [1.0, 2.0]):
        assert backing_array(values) is None
        copy = to_float64_array(values)
        assert list(copy) == list(np.asarray(values, dtype=np.float64).ravel())
        assert not np.shares_memory(as_numpy(copy), np.asarray(values))

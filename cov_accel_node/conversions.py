"""numpy <-> ROS float64[] conversions and request assembly.

rclpy's generated setters take an ``array.array('d')`` as is but iterate any
other sequence element by element (and reject numpy arrays), which costs seconds
for an 8 MB matrix. Everything here moves whole buffers with one memcpy.
"""

from __future__ import annotations

import array

import numpy as np


def backing_array(values) -> array.array | None:
    """The ``array.array('d')`` whose whole buffer ``values`` is, in C order (a numpy
    view made with ``np.frombuffer``, e.g. ``fpga_sim.engine_format.result_matrix``), or
    None."""
    if not (isinstance(values, np.ndarray) and values.dtype == np.float64
            and values.flags.c_contiguous):
        return None
    base = values
    while isinstance(base, np.ndarray):
        base = base.base
    owner = base.obj if isinstance(base, memoryview) else None
    if (isinstance(owner, array.array) and owner.typecode == "d" and len(owner) == values.size
            and owner.buffer_info()[0] == values.ctypes.data):
        return owner
    return None


def float64_matrix(rows: int, cols: int) -> np.ndarray:
    """A zeroed (rows, cols) float64 array whose buffer is a whole ``array.array('d')``
    (``backing_array`` finds it): ``to_float64_array`` hands it to a message without a
    copy."""
    return np.frombuffer(array.array("d", [0.0]) * (rows * cols),
                         dtype=np.float64).reshape(rows, cols)


def to_float64_array(values) -> array.array:
    """An ``array.array('d')`` holding ``values`` (any array-like) in C order; the
    array itself, without a copy, when ``values`` is a view of a whole one
    (``backing_array``): the rtl backend's answers are assembled in one."""
    owner = backing_array(values)
    if owner is not None:
        return owner
    flat = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
    out = array.array("d")
    out.frombytes(memoryview(flat).cast("B"))
    return out


def as_numpy(values) -> np.ndarray:
    """A float64 numpy view of a float64[] field (``array.array``) or a copy of a list."""
    if isinstance(values, array.array) and values.typecode == "d":
        return np.frombuffer(values, dtype=np.float64) if len(values) else np.empty(0)
    return np.asarray(values, dtype=np.float64).reshape(-1)


def new_message(msg_type):
    """A new ``msg_type`` whose float64[] fields keep the ``array.array('d')`` they are
    given. The generated setters copy it (``array.array('d', value)``: 0.1-0.5 ms for
    a 3 MB covariance) unless the message checks its fields (``check_fields=True``,
    otherwise off unless ROS_PYTHON_CHECK_FIELDS=1), which takes an array.array of
    type 'd' as it is; the other checks are a type test per field."""
    return msg_type(check_fields=True)


def fill_request(request, P, dydxv, dydhd, padd, frame_id: str = ""):
    """Fill a ``ComputeCovariance.Request`` from numpy arrays in the shapes of
    ``fpga_sim.block_augment`` (P (N, N); dydxv (n, 6, 13); dydhd (n, 6, 3);
    padd (3, 3) shared or (n, 3, 3) per feature). Returns the request."""
    P = np.asarray(P, dtype=np.float64)
    dydxv = np.asarray(dydxv, dtype=np.float64)
    request.header.frame_id = frame_id
    request.state_dim = int(P.shape[0]) if P.ndim == 2 else int(round(np.sqrt(P.size)))
    request.num_features = int(dydxv.size // 78)
    request.p = to_float64_array(P)
    request.dydxv = to_float64_array(dydxv)
    request.dydhd = to_float64_array(dydhd)
    request.padd = to_float64_array(padd)
    return request


def response_matrix(response) -> np.ndarray:
    """The augmented covariance of a successful response as an (M, M) array."""
    side = int(response.state_dim)
    flat = as_numpy(response.p)
    if flat.size != side * side:
        raise ValueError(f"response holds {flat.size} values for state_dim {side}")
    return flat.reshape(side, side)

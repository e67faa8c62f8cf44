"""The cov_accel_msgs interface package is built into the venv with the fields
the issue fixes (names are a contract with users' SLAM nodes)."""

import array

REQUEST_FIELDS = {"header", "state_dim", "p", "num_features", "dydxv", "dydhd", "padd"}
RESPONSE_FIELDS = {"success", "message", "state_dim", "p", "timing"}
TIMING_FIELDS = {
    "header", "request_id", "backend", "num_features", "state_dim_in", "lanes",
    "compute_cycles", "total_cycles", "multiplications", "clock_hz", "fpga_time_s",
    "backend_wall_s", "service_wall_s", "max_abs_error", "success",
    "clock_source", "link_time_s", "device_time_s", "dv_cols", "dv_cols_skipped",
}


def test_service_and_message_types_import():
    from cov_accel_msgs.msg import AccelTiming
    from cov_accel_msgs.srv import ComputeCovariance

    assert REQUEST_FIELDS <= set(ComputeCovariance.Request.get_fields_and_field_types())
    assert RESPONSE_FIELDS <= set(ComputeCovariance.Response.get_fields_and_field_types())
    assert TIMING_FIELDS <= set(AccelTiming.get_fields_and_field_types())
    types = ComputeCovariance.Response.get_fields_and_field_types()
    assert types["timing"] == "cov_accel_msgs/AccelTiming"
    assert types["p"] == "sequence<double>"
    timing = AccelTiming.get_fields_and_field_types()
    # appended last, so that records of the older layouts still read (bag_io.upgrade_cdr)
    assert list(timing)[-2:] == ["dv_cols", "dv_cols_skipped"]
    assert (timing["dv_cols"], timing["dv_cols_skipped"]) == ("uint16", "uint8")


def test_service_event_type_exists_for_introspection():
    from cov_accel_msgs.srv import ComputeCovariance

    event_fields = ComputeCovariance.Event.get_fields_and_field_types()
    assert {"info", "request", "response"} <= set(event_fields)


def test_float_arrays_take_array_array_without_copy_to_lists():
    from cov_accel_msgs.srv import ComputeCovariance

    request = ComputeCovariance.Request()
    request.p = array.array("d", [1.0] * 169)
    assert isinstance(request.p, array.array) and len(request.p) == 169

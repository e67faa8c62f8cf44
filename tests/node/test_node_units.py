"""In-process unit tests (no node process): the request handler against fake
backends (errors, non-finite results), the rtl backend layer against a fake
Coprocessor, and the MCAP timing log (schema text, readers, crash recovery)."""

from __future__ import annotations

import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from cov_accel_msgs.msg import AccelTiming
from cov_accel_msgs.srv import ComputeCovariance
from node_harness import bits_equal

import fpga_sim
from cov_accel_node.backends import BackendError, BackendResult, GoldenBackend, make_backend
from cov_accel_node.conversions import fill_request, response_matrix
from cov_accel_node.handler import RequestHandler
from cov_accel_node.interfaces import ros2msg_definition
from cov_accel_node.timing_log import TimingLog, iter_records, read_timings, recover
from fpga_sim import Limits, ValidationError, block_augment
from fpga_sim import engine_format as fmt
from fpga_sim.scenarios import random_scenario


def _request(n=2, m=1, seed=0):
    job = random_scenario(np.random.default_rng(seed), m, n)
    return fill_request(ComputeCovariance.Request(), job.P, job.dydxv, job.dydhd, job.padd), job


class FlakyBackend(GoldenBackend):
    """Fails the first call with ``error``, then computes like golden."""

    def __init__(self, error=None, result=None):
        super().__init__(36, 125e6)
        self.error, self.result, self.calls = error, result, 0

    def compute(self, job):
        self.calls += 1
        if self.calls == 1 and self.error is not None:
            raise self.error
        if self.calls == 1 and self.result is not None:
            return self.result(job)
        return super().compute(job)


def _handle(handler, request, request_id=1):
    response = ComputeCovariance.Response()
    timing = handler.handle(request, response, request_id)
    return response, timing


@pytest.mark.parametrize("error,expected", [
    (BackendError("the simulator (pid 42) died: killed by SIGKILL."),
     "the golden backend failed: the simulator (pid 42) died: killed by SIGKILL."),
    (ValidationError("the job (n = 2, N = 19) exceeds the engine (MAX_N 1, MAX_STATE 613)."),
     "exceeds the engine"),
    (ZeroDivisionError("boom"), "internal error in the golden backend: ZeroDivisionError"),
])
def test_backend_errors_become_answers(error, expected):
    handler = RequestHandler(FlakyBackend(error=error), Limits())
    request, job = _request()
    response, timing = _handle(handler, request)
    assert response.success is False and expected in response.message
    assert timing.success is False and timing.request_id == 1
    assert (timing.dv_cols, timing.dv_cols_skipped) == (0, 0)  # never ran
    response, timing = _handle(handler, request, 2)  # the next one works
    assert response.success, response.message
    assert timing.dv_cols == fmt.ALL_COLS
    assert bits_equal(response_matrix(response),
                      block_augment(job.P, job.dydxv, job.dydhd, job.padd))


def test_non_finite_and_misshapen_results_refused():
    def inf_result(job):
        cov = block_augment(job.P, job.dydxv, job.dydhd, job.padd)
        cov[20, 3] = np.inf
        return BackendResult(cov, 1, 2, 3, 36, 1e-8, 1e-3)

    handler = RequestHandler(FlakyBackend(result=inf_result), Limits())
    response, _ = _handle(handler, _request()[0])
    assert not response.success
    assert "not finite (inf at row 20, column 3)" in response.message

    def small_result(job):
        return BackendResult(np.zeros((3, 3)), 1, 2, 3, 36, 1e-8, 1e-3)

    handler = RequestHandler(FlakyBackend(result=small_result), Limits())
    response, _ = _handle(handler, _request()[0])
    assert not response.success and "returned a (3, 3) matrix" in response.message


def test_limits_and_validate():
    handler = RequestHandler(GoldenBackend(36, 125e6), Limits(max_n=1), validate=True)
    response, timing = _handle(handler, _request(n=2)[0])
    assert not response.success and timing.dv_cols == 0  # refused by validation
    assert "num_features is 2; it must be between 1 and 1." in response.message
    response, timing = _handle(handler, _request(n=1)[0])
    assert response.success and 0 <= timing.max_abs_error < 1e-12


def test_timing_fields_of_golden():
    handler = RequestHandler(GoldenBackend(6, 100e6), Limits())
    request, job = _request(n=3, m=0)
    request.header.frame_id = "camera"
    response, t = _handle(handler, request, 9)
    assert response.success
    mults = fpga_sim.our_multiplications(3, 13)
    assert (t.request_id, t.backend, t.num_features, t.state_dim_in, t.lanes) == \
        (9, "golden", 3, 13, 6)
    assert t.multiplications == mults and t.compute_cycles == -(-mults // 6)
    words_in, words_out = fmt.in_words(13, 3, fmt.PADD_SHARED), fmt.out_words(13, 3)
    assert (words_in, words_out) == (13 * 13 + 96 * 3 + 9, 6 * 3 * 13 + 18 * 19 // 2)
    assert t.total_cycles == words_in + max(t.compute_cycles, -(-words_out // 4))
    assert t.fpga_time_s == pytest.approx(t.total_cycles / 100e6)
    assert t.header.frame_id == "camera" and np.isnan(t.max_abs_error)
    assert (t.dv_cols, t.dv_cols_skipped) == (fmt.ALL_COLS, 0)  # a software backend: all 13


class FakeCoprocessorError(RuntimeError):
    pass


class FakeCoprocessor:
    instances: list = []

    def __init__(self, **kwargs):
        self.kwargs, self.started, self.closed, self.calls = kwargs, False, False, 0
        FakeCoprocessor.instances.append(self)

    def start(self, cancel=None):
        self.started = True
        self.kwargs["log"]("building the model: 100%")

    def close(self):
        self.closed = True

    def compute_job(self, job):  # the backend hands over the handler's validated job
        self.calls += 1
        if self.calls == 1:
            raise FakeCoprocessorError("the simulator (pid 7) hung for 30 s; restarted it.")

        class R:
            covariance = block_augment(job.P, job.dydxv, job.dydhd, job.padd)
            compute_cycles, total_cycles, multiplications, lanes = 100, 250, 3000, 36
            fpga_time_s, sim_wall_s, wall_s = 2e-6, 0.01, 0.02
            link_time_s, device_time_s = 3e-6, 5e-6
            dv_cols = fmt.CIVERA_COLS  # the mask the engine ran with
        return R()


def test_rtl_backend_layer(monkeypatch):
    monkeypatch.setattr(fpga_sim, "Coprocessor", FakeCoprocessor, raising=False)
    monkeypatch.setattr(fpga_sim, "CoprocessorError", FakeCoprocessorError, raising=False)
    logged = []
    backend = make_backend("rtl", lanes=36, clock_hz=125e6, limits=Limits(10, 73),
                           timeout_s=5.0, pool_size=2, log=logged.append)
    cop = FakeCoprocessor.instances[-1]
    assert cop.kwargs["limits"] == Limits(10, 73) and cop.kwargs["pool_size"] == 2
    assert cop.kwargs["timeout_s"] == 5.0 and cop.kwargs["lanes"] == 36
    with backend:
        assert cop.started and logged == ["building the model: 100%"]
        handler = RequestHandler(backend, Limits(10, 73))
        response, _ = _handle(handler, _request()[0])
        assert not response.success
        assert response.message == ("the rtl backend failed: the simulator (pid 7) hung for "
                                    "30 s; restarted it.")
        response, t = _handle(handler, _request()[0])
        assert response.success
        assert (t.compute_cycles, t.total_cycles, t.multiplications) == (100, 250, 3000)
        assert (t.fpga_time_s, t.backend_wall_s) == (2e-6, 0.02)
        assert (t.link_time_s, t.device_time_s) == (3e-6, 5e-6)
        assert (t.dv_cols, t.dv_cols_skipped) == (fmt.CIVERA_COLS, 6)
        assert t.clock_source == backend.clock_source
        assert t.clock_source.startswith("clock_hz 125 MHz given, overriding profile ")
    assert cop.closed


def test_rtl_backend_without_coprocessor(monkeypatch):
    monkeypatch.delattr(fpga_sim, "Coprocessor", raising=False)
    with pytest.raises(BackendError, match="use backend:=golden"):
        make_backend("rtl")


# ---- timing log -------------------------------------------------------------------

def _timing(i: int) -> AccelTiming:
    t = AccelTiming()
    t.header.stamp.sec, t.header.stamp.nanosec = 1_700_000_000 + i, 5
    t.header.frame_id = f"f{i}"
    t.request_id, t.backend, t.num_features, t.success = i, "golden", i % 7 + 1, True
    t.max_abs_error = float("nan")
    return t


def test_schema_text_has_dependencies():
    text = ros2msg_definition("cov_accel_msgs/msg/AccelTiming")
    first, header, time_def = text.split("=" * 80 + "\n")
    assert "std_msgs/Header header" in first and "float64 max_abs_error" in first
    assert header.startswith("MSG: std_msgs/Header\n")
    assert "builtin_interfaces/Time stamp" in header
    assert time_def.startswith("MSG: builtin_interfaces/Time\n") and "uint32 nanosec" in time_def


def test_log_readers(tmp_path):
    path = tmp_path / "log.mcap"
    with TimingLog(path) as log:
        for i in range(1, 6):
            log.write(_timing(i))
    with pytest.raises(FileExistsError):
        TimingLog(path)
    assert [t.request_id for t in read_timings(path)] == [1, 2, 3, 4, 5]
    from mcap_ros2.reader import read_ros2_messages

    decoded = [m.ros_msg for m in read_ros2_messages(str(path))]
    assert [m.header.frame_id for m in decoded] == ["f1", "f2", "f3", "f4", "f5"]
    assert decoded[0].header.stamp.sec == 1_700_000_001
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(path) as reader:
        (conn,) = reader.connections
        store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        ids = [store.deserialize_cdr(raw, conn.msgtype).request_id
               for _, _, raw in reader.messages()]
    assert ids == [1, 2, 3, 4, 5]


def test_crash_loses_nothing_written(tmp_path):
    """A process killed (os._exit, no close) after 7 records leaves 7 readable records;
    recover() turns the file into a finished log that rosbags opens."""
    path = tmp_path / "crash.mcap"
    script = textwrap.dedent(f"""
        import os
        from cov_accel_msgs.msg import AccelTiming
        from cov_accel_node.timing_log import TimingLog
        log = TimingLog({str(path)!r})
        for i in range(1, 8):
            t = AccelTiming(); t.request_id = i; t.backend = "golden"
            log.write(t, stamp_ns=1000 + i)
        os._exit(0)  # as a crash: no close, no footer
    """)
    subprocess.run([sys.executable, "-c", script], check=True, timeout=60)
    assert [t.request_id for t in read_timings(path)] == list(range(1, 8))
    # a record cut in the middle (a crash while writing it) costs only that record
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:-40])  # into the last chunk (its message index is 31 bytes)
    assert [t.request_id for t in read_timings(cut)] == list(range(1, 7))
    fixed = tmp_path / "fixed.mcap"
    assert recover(path, fixed) == 7
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([Path(fixed)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        assert r.message_count == 7
        (conn,) = r.connections
        assert [r.deserialize(raw, conn.msgtype).request_id
                for conn, _, raw in r.messages()] == list(range(1, 8))
    assert len(list(iter_records(fixed))) == 7


# ---- older AccelTiming layouts ---------------------------------------------------------

OLD_ACCEL_TIMING = """std_msgs/Header header
uint64 request_id
string backend
uint32 num_features
uint32 state_dim_in
uint32 lanes
uint64 compute_cycles
uint64 total_cycles
uint64 multiplications
float64 clock_hz
float64 fpga_time_s
float64 backend_wall_s
float64 service_wall_s
float64 max_abs_error
bool success
"""


# the layout of issue 14 (committed bags/ were recorded with it): before dv_cols
ISSUE14_ACCEL_TIMING = OLD_ACCEL_TIMING + """string clock_source
float64 link_time_s
float64 device_time_s
"""


def _old_log(path: Path, schema_text: str, count: int = 3, layout: str = OLD_ACCEL_TIMING,
             **extra) -> None:
    """A timing log as the node wrote it with an older AccelTiming (``layout``: before
    clock_source / link_time_s / device_time_s, or before dv_cols / dv_cols_skipped): the
    old schema text and old-layout CDR (serialised by rosbags from the old text); ``extra``:
    the values of the layout's fields beyond OLD_ACCEL_TIMING's."""
    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(layout, "cov_accel_msgs/msg/AccelTiming"))
    old = store.types["cov_accel_msgs/msg/AccelTiming"]
    header, stamp = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2")
        schema = writer.register_schema("cov_accel_msgs/msg/AccelTiming", "ros2msg",
                                        schema_text.encode())
        channel = writer.register_channel("/cov_accel/timing", "cdr", schema)
        for i in range(count):
            msg = old(header=header(stamp=stamp(sec=i, nanosec=0), frame_id=f"f{i}"),
                      request_id=i + 1, backend="rtl", num_features=i + 1, state_dim_in=13,
                      lanes=36, compute_cycles=100 + i, total_cycles=200 + i,
                      multiplications=300, clock_hz=125e6, fpga_time_s=(200 + i) / 125e6,
                      backend_wall_s=0.1, service_wall_s=0.2, max_abs_error=float("nan"),
                      success=True, **extra)
            data = store.serialize_cdr(msg, "cov_accel_msgs/msg/AccelTiming")
            writer.add_message(channel, log_time=i, data=bytes(data), publish_time=i)
        writer.finish()


def test_old_timing_layout_reads(tmp_path):
    """A log of the older AccelTiming reads: every old field as written, the appended
    fields 'not recorded' (empty, NaN, dv_cols 0)."""
    path = tmp_path / "old.mcap"
    _old_log(path, OLD_ACCEL_TIMING)
    records = read_timings(path)
    assert [(t.request_id, t.total_cycles, t.header.frame_id) for t in records] == \
        [(1, 200, "f0"), (2, 201, "f1"), (3, 202, "f2")]
    assert all(t.fpga_time_s == t.total_cycles / 125e6 and t.success for t in records)
    assert all(t.clock_source == "" and np.isnan(t.link_time_s) and np.isnan(t.device_time_s)
               for t in records)
    assert all((t.dv_cols, t.dv_cols_skipped) == (0, 0) for t in records)


def test_issue14_timing_layout_reads(tmp_path, capsys):
    """A log of issue 14's AccelTiming (clock_source, link and device time; no dv_cols),
    the layout of the committed bags: its fields as written, dv_cols 0 ('not recorded'),
    which the table prints as '-'."""
    from cov_accel_node.timing_log import main as table_main

    path = tmp_path / "issue14.mcap"
    _old_log(path, ISSUE14_ACCEL_TIMING, layout=ISSUE14_ACCEL_TIMING, clock_source="profile x",
             link_time_s=3e-6, device_time_s=5e-6)
    records = read_timings(path)
    assert [t.request_id for t in records] == [1, 2, 3]
    assert all((t.clock_source, t.link_time_s, t.device_time_s) == ("profile x", 3e-6, 5e-6)
               for t in records)
    assert all((t.dv_cols, t.dv_cols_skipped) == (0, 0) for t in records)
    assert table_main([str(path)]) == 0
    rows = capsys.readouterr().out.splitlines()[2:5]
    assert all(row.split()[6:8] == ["-", "-"] for row in rows), rows


def test_timing_table_shows_the_columns_skipped(tmp_path, capsys):
    from cov_accel_node.timing_log import main as table_main

    path = tmp_path / "log.mcap"
    with TimingLog(path) as log:
        for i, (cols, skipped) in enumerate(((fmt.CIVERA_COLS, 6), (fmt.ALL_COLS, 0)), 1):
            t = _timing(i)
            t.dv_cols, t.dv_cols_skipped = cols, skipped
            log.write(t)
    assert [(t.dv_cols, t.dv_cols_skipped) for t in read_timings(path)] == \
        [(fmt.CIVERA_COLS, 6), (fmt.ALL_COLS, 0)]
    assert table_main([str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1].split()[6:8] == ["dv_cols", "skip"]
    assert [row.split()[6:8] for row in out[2:4]] == [["0x007f", "6"], ["0x1fff", "0"]]


def test_other_timing_layouts_are_refused(tmp_path):
    from cov_accel_node.bags.bag_io import BagError

    path = tmp_path / "changed.mcap"
    _old_log(path, OLD_ACCEL_TIMING.replace("uint32 lanes", "uint16 lanes"), count=1)
    with pytest.raises(BagError, match="differ from the installed cov_accel_msgs"):
        read_timings(path)


def test_upgrade_cdr_aligns_the_appended_fields():
    from rclpy.serialization import deserialize_message, serialize_message

    from cov_accel_node.bags.bag_io import upgrade_cdr

    t = AccelTiming(request_id=5, backend="golden", total_cycles=123, success=True,
                    clock_source="x", link_time_s=1.0, device_time_s=2.0)
    new = serialize_message(t)
    # the same record without the appended fields, as the old layout ends: after `success`
    t.success = False
    flipped = serialize_message(t)
    end = next(i for i in range(len(new)) if new[i] != flipped[i]) + 1
    old = new[:end]
    added = [("string", "clock_source"), ("float64", "link_time_s"),
             ("float64", "device_time_s"), ("uint16", "dv_cols"), ("uint8", "dv_cols_skipped")]
    upgraded = upgrade_cdr(old, added)
    back = deserialize_message(upgraded, AccelTiming)
    assert (back.request_id, back.backend, back.total_cycles, back.success) == \
        (5, "golden", 123, True)
    assert back.clock_source == "" and np.isnan(back.link_time_s) and np.isnan(back.device_time_s)
    assert (back.dv_cols, back.dv_cols_skipped) == (0, 0)
    # issue 14's layout ends after device_time_s (the float64 2.0 above)
    t.success, t.dv_cols, t.dv_cols_skipped = True, fmt.CIVERA_COLS, 6
    new = serialize_message(t)
    end = new.rindex(struct.pack("<d", 2.0)) + 8
    back = deserialize_message(upgrade_cdr(new[:end], added[3:]), AccelTiming)
    assert (back.clock_source, back.link_time_s, back.device_time_s) == ("x", 1.0, 2.0)
    assert (back.dv_cols, back.dv_cols_skipped) == (0, 0) and back.request_id == 5
    assert deserialize_message(new, AccelTiming).dv_cols == fmt.CIVERA_COLS


def test_log_table_marks_unchecked_error(tmp_path, capsys):
    """The log's table prints a NaN max_abs_error (validation off: nothing compared) as
    '-', a measured one as a number."""
    path = tmp_path / "log.mcap"
    checked, unchecked = _timing(1), _timing(2)
    checked.max_abs_error, unchecked.max_abs_error = 3.5e-19, float("nan")
    with TimingLog(path) as log:
        log.write(checked)
        log.write(unchecked)
    from cov_accel_node.timing_log import main as timing_log_main

    assert timing_log_main([str(path)]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()
            if line.split()[:1] in (["1"], ["2"])]
    assert [row[-1] for row in rows] == ["3.50e-19", "-"]

"""cov_accel_node.diagnostics without ROS: the level logic (OK / WARN after a restart
within the window / ERROR when the backend cannot serve), restart counting from the
simulators' start counts, the request statistics and the key-values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cov_accel_node.diagnostics import (
    ERROR,
    OK,
    WARN,
    BackendHealth,
    CoprocessorDiagnostics,
    RequestStats,
    SimulatorState,
)


def rtl(*sims: tuple[int, bool, int], started: bool = True) -> BackendHealth:
    """rtl health with simulators given as (pid, running, starts)."""
    return BackendHealth("rtl", 36, 125e6, started, build_id="cov_engine-abc",
                         simulators=tuple(SimulatorState(i, pid, running, starts)
                                          for i, (pid, running, starts) in enumerate(sims)))


def values(status) -> dict[str, str]:
    return dict(status.values)


def test_ok_warn_error_and_recovery():
    diag = CoprocessorDiagnostics("clock_hz parameter (default)", "/tmp/t.mcap",
                                  restart_window_s=60.0)
    stats = RequestStats()
    seen = []
    timeline = [  # (now, health): start, kill, restart by the next request, window ends
        (0.0, rtl((100, True, 1))),
        (1.0, rtl((100, False, 1))),
        (2.0, rtl((100, False, 1))),
        (3.0, rtl((200, True, 2))),
        (62.9, rtl((200, True, 2))),
        (63.1, rtl((200, True, 2))),
    ]
    for now, health in timeline:
        seen.append(diag.status(health, stats, now).level)
    assert seen == [OK, ERROR, ERROR, WARN, WARN, OK]
    assert diag.restarts == 1
    assert values(diag.status(rtl((200, True, 2)), stats, 64.0))["simulator_pids"] == "200"


def test_error_when_not_started_or_closed():
    diag = CoprocessorDiagnostics("clock_hz parameter", "none")
    stats = RequestStats()
    status = diag.status(None, stats, 0.0, "rtl", 36, 125e6)
    assert status.level == ERROR
    assert values(status)["backend"] == "rtl" and values(status)["simulator_pids"] == "-"
    assert diag.status(rtl((100, True, 1), started=False), stats, 1.0).level == ERROR


def test_pool_partly_down_warns_and_counts_every_restart():
    diag = CoprocessorDiagnostics("x", "none", restart_window_s=10.0)
    stats = RequestStats()
    assert diag.status(rtl((1, True, 1), (2, True, 1)), stats, 0.0).level == OK
    status = diag.status(rtl((1, True, 1), (2, False, 1)), stats, 1.0)
    assert status.level == WARN and "1 of 2" in status.message
    # two restarts of slot 1 between two snapshots, one of slot 0
    status = diag.status(rtl((3, True, 2), (4, True, 3)), stats, 2.0)
    assert status.level == WARN and diag.restarts == 3
    assert values(status)["restarts"] == "3" and values(status)["restarts_last_window"] == "3"
    assert values(status)["simulator_pids"] == "3, 4"
    assert diag.status(rtl((3, True, 2), (4, True, 3)), stats, 12.5).level == OK
    assert values(diag.status(rtl((3, True, 2), (4, True, 3)), stats, 13.0))["restarts"] == "3"


def test_software_backend_is_ok():
    diag = CoprocessorDiagnostics("clock_hz parameter (default)", "/x.mcap")
    status = diag.status(BackendHealth("golden", 36, 125e6, True), RequestStats(), 0.0)
    assert status.level == OK
    kv = values(status)
    assert kv["build_id"] == "-" and kv["simulator_pids"] == "-" and kv["backend"] == "golden"


def test_request_stats_and_key_values():
    stats = RequestStats(window=50)
    rng = np.random.default_rng(1)
    lat = rng.uniform(0.001, 0.1, 200)
    for k, x in enumerate(lat):
        stats.record(k % 10 != 0, float(x))
    stats.record(False, None)  # internal error: counted, no latency
    served, refused, last, p95 = stats.snapshot()
    assert (served, refused) == (180, 21)
    assert last == lat[-1]
    assert p95 == pytest.approx(np.percentile(lat[-50:], 95))
    diag = CoprocessorDiagnostics("clock_hz parameter", "/logs/t.mcap")
    kv = values(diag.status(rtl((7, True, 1)), stats, 0.0))
    assert list(kv) == ["backend", "lanes", "clock_hz", "clock_source", "build_id",
                        "simulator_pids", "restarts", "restarts_last_window",
                        "requests_served", "requests_refused", "last_latency_ms",
                        "p95_latency_ms", "last_dv_cols", "requests_with_skipped_columns",
                        "timing_log"]
    assert kv["requests_served"] == "180" and kv["requests_refused"] == "21"
    assert float(kv["last_latency_ms"]) == pytest.approx(lat[-1] * 1e3, abs=1e-3)
    assert float(kv["p95_latency_ms"]) == pytest.approx(p95 * 1e3, abs=1e-3)
    assert kv["build_id"] == "cov_engine-abc" and kv["clock_hz"] == "125000000"
    assert kv["timing_log"] == "/logs/t.mcap" and kv["clock_source"] == "clock_hz parameter"
    assert kv["last_dv_cols"] == "-" and kv["requests_with_skipped_columns"] == "0"
    empty = values(diag.status(rtl((7, True, 1)), RequestStats(), 1.0))
    assert empty["last_latency_ms"] == "-" and empty["p95_latency_ms"] == "-"
    assert empty["last_dv_cols"] == "-"


def test_dv_cols_of_the_requests():
    """The last served request's DV_COLS and how many served requests skipped columns;
    refused requests (dv_cols 0) change neither."""
    stats = RequestStats()
    diag = CoprocessorDiagnostics("x", "none")
    for success, cols in ((True, 0x007F), (True, 0x1FFF), (True, 0x007F), (False, 0)):
        stats.record(success, 0.01, cols)
    kv = values(diag.status(rtl((7, True, 1)), stats, 0.0))
    assert kv["last_dv_cols"] == "0x007f (6 of 13 skipped)"
    assert kv["requests_with_skipped_columns"] == "2"
    stats.record(True, 0.01, 0x1FFF)
    kv = values(diag.status(rtl((7, True, 1)), stats, 0.0))
    assert kv["last_dv_cols"] == "0x1fff (0 of 13 skipped)"
    assert kv["requests_with_skipped_columns"] == "2"


def test_bad_window():
    with pytest.raises(ValueError):
        CoprocessorDiagnostics("x", "none", restart_window_s=0.0)
    assert math.isnan(RequestStats().snapshot()[3])

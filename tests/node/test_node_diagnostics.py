"""/diagnostics of a running node on the rtl backend: one DiagnosticStatus for the
coprocessor at 1 Hz; killing the simulator turns it ERROR, the restart that the next
request causes turns it WARN, and it is OK again when the restart window
(``diagnostics_restart_window_s``, 4 s here instead of 60) has passed.

Skipped only while ``fpga_sim.Coprocessor`` does not import."""

from __future__ import annotations

import time

import numpy as np
import pytest
from node_harness import connect
from test_node_rtl import kill_simulators

from fpga_sim import profiles
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 71
WINDOW_S = 4.0
LEVEL = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}

pytest.importorskip("fpga_sim.coprocessor")


class Watcher:
    """Collects the coprocessor status of every /diagnostics message."""

    def __init__(self, client):
        from diagnostic_msgs.msg import DiagnosticArray

        self.client = client
        self.seen: list[tuple[float, str, str, dict]] = []  # (t, level, message, values)
        self.sub = client.node.create_subscription(DiagnosticArray, "/diagnostics",
                                                   self._take, 10)

    def _take(self, msg) -> None:
        for status in msg.status:
            if status.name == "cov_accel: coprocessor":
                level = LEVEL[status.level[0] if isinstance(status.level, bytes)
                              else int(status.level)]
                self.seen.append((time.monotonic(), level, status.message,
                                  {kv.key: kv.value for kv in status.values}))

    def mark(self) -> int:
        return len(self.seen)

    def max_gap(self) -> float:
        """The longest time between two statuses seen so far (the node's 1 Hz, stretched
        by the machine's load)."""
        times = [s[0] for s in self.seen]
        return max(np.diff(times), default=1.0)

    def wait_for(self, level: str, timeout_s: float, since: int | None = None) -> dict:
        """Spin until a status of ``level`` arrives (or has arrived since the mark
        ``since``); its key-values."""
        start = len(self.seen) if since is None else since
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.client.spin_once(0.1)
            for index in range(start, len(self.seen)):
                _, got, _, values = self.seen[index]
                if got == level:
                    self.found = index
                    return values
        raise AssertionError(f"no {level} within {timeout_s} s; levels seen: "
                             f"{[s[1] for s in self.seen]}")


def test_level_follows_the_simulator(start_node, ros_context, capsys):
    node = start_node("rtl", request_timeout_s=20.0, diagnostics_restart_window_s=WINDOW_S)
    client = connect(node, ros_context, "diag_client")
    try:
        watch = Watcher(client)
        ok = watch.wait_for("OK", 20.0)
        default = profiles.default()  # the node runs on the default profile
        assert ok["backend"] == "rtl" and ok["lanes"] == str(default.lanes)
        assert float(ok["clock_hz"]) == pytest.approx(default.clock_hz)
        assert ok["clock_source"] == profiles.clock_source(default, None)
        assert ok["build_id"] not in ("", "-") and ok["restarts"] == "0"
        first_pid = int(ok["simulator_pids"])
        assert ok["timing_log"] == str(node.timing_log.resolve())
        kill_simulators(node)
        down = watch.wait_for("ERROR", 3 * watch.max_gap() + 2.0)
        assert down["simulator_pids"] == "-"

        job = random_scenario(np.random.default_rng(3), 2, 4)
        # the WARN window opens at the restart, in the middle of this call, and the status
        # arrives while it spins: a loaded machine may have closed the window again
        # before the call returns, so the WARN counts from here
        before_call = watch.mark()
        response, _, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd, timeout_s=180)
        assert response.success, response.message  # restarted before the job was sent
        warn = watch.wait_for("WARN", 3 * watch.max_gap() + 2.0, since=before_call)
        assert warn["restarts"] == "1" and int(warn["simulator_pids"]) != first_pid
        # OK once the window has passed: within the window plus two of the longest gaps
        # between statuses measured so far (a late timer), from the first WARN
        first_warn = watch.found
        bound = WINDOW_S + 2 * watch.max_gap() + 1.0
        back = watch.wait_for("OK", max(0.0, watch.seen[first_warn][0] + bound
                                        - time.monotonic()), since=first_warn)
        assert back["restarts"] == "1" and back["restarts_last_window"] == "0"
        # (a WARN sent while the call was computing does not count it yet: the OK does)
        assert back["requests_served"] == "1" and back["requests_refused"] == "0"
        assert float(back["last_latency_ms"]) > 0 and float(back["p95_latency_ms"]) > 0
        gaps = np.diff([s[0] for s in watch.seen])  # 1 Hz
        assert 0.8 < float(np.median(gaps)) < 1.2, gaps
        levels = [s[1] for s in watch.seen]
        compact = [lv for k, lv in enumerate(levels) if k == 0 or levels[k - 1] != lv]
        assert compact == ["OK", "ERROR", "WARN", "OK"], levels
        with capsys.disabled():  # the observed sequence, for the record
            for t, level, message, _ in watch.seen:
                if level != "OK" or t == watch.seen[-1][0]:
                    print(f"\n  {t - watch.seen[0][0]:6.1f} s {level:5s} {message}", end="")
            print()
    finally:
        client.close()

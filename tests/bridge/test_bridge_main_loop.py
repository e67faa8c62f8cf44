"""The sim harness's main loop (fpga_sim/hdl/cov_sim_main.cpp) against cocotb's own.

The harness's clock is raised by its main loop, which skips the VPI work of the time slots
in which nothing on the cocotb side can be due. The same cocotb test module
(cocotb_clock_probe.py: timers on and between edges, edges of a signal changing while
Python sleeps, First, ReadWrite / ReadOnly / NextTimeStep, writes, a long sleep) runs on
clock_probe.v built both ways: with the harness's main loop, and with cocotb's main loop
around a Verilog delay-loop clock (--timing, the harness's clock before). Every step must
fire at the same simulated time and see the same values.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from fpga_sim.build import build, harness_clock_spec
from fpga_sim.simulator import simulator_env

HERE = Path(__file__).resolve().parent
PORTS = ("clk", "rst", "every", "clk_period_ps", "count", "tick", "phase")


def _trace(tmp_path: Path, timing_clock: bool) -> dict:
    model = build(harness_clock_spec("clock_probe", (HERE / "clock_probe.v",), PORTS,
                                     timing_clock=timing_clock), log=lambda m: None)
    out = tmp_path / f"trace_{int(timing_clock)}.json"
    env = simulator_env(model, "cocotb_clock_probe", extra={
        "PROBE_OUT": str(out), "COCOTB_LOG_LEVEL": "WARNING",
        "COCOTB_RESULTS_FILE": str(tmp_path / f"results_{int(timing_clock)}.xml")})
    done = subprocess.run([str(model.executable)], env=env, cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0 and out.is_file(), done.stdout[-2000:] + done.stderr[-2000:]
    return json.loads(out.read_text())


def test_main_loop_serves_every_wait(tmp_path):
    """The harness's main loop alone (one small build): the waits fire where the clock and
    the probe's counter say they must."""
    ours = _trace(tmp_path, timing_clock=False)
    period = ours["period"]
    steps = {what: (t, count, tick) for what, t, count, tick in ours["trace"]}
    assert [what for what, *_ in ours["trace"]] == list(steps)  # every step ran, once
    # the clock: one count per period; a timer ending on an edge runs before that edge
    assert steps["timer 10"][:2] == (14 * period, 9) and steps["timer half"][1] == 10
    assert steps["timer 3.5"][:2] == (18 * period, 13)
    assert steps["timer 100000"][1] - steps["timer 7 ps"][1] == 100_000
    # a signal that changed while Python slept woke it at the edge that changed it
    assert all(steps[f"rise {i}"][0] % period == 0 and steps[f"rise {i}"][2] == 1
               for i in range(3))
    assert steps["rise 1"][0] - steps["rise 0"][0] == 74 * period
    assert steps["fall"][0] - steps["rise 2"][0] == 37 * period and steps["fall"][2] == 0
    assert [steps[f"change {i}"][0] for i in range(1, 4)] == [
        steps["change 0"][0] + k * 5 * period for k in (1, 2, 3)]
    assert steps["first: timer"][0] - steps["change 3"][0] == 50 * period
    assert steps["first: change"][2] == 1 - steps["first: timer"][2]
    # ReadWrite and ReadOnly in the same time step, NextTimeStep at the next edge
    assert steps["readwrite"][0] == steps["readonly"][0] == steps["first: change"][0]
    assert steps["next time step"][0] == steps["readonly"][0] + period
    assert steps["reset again"][1] == 0


@pytest.mark.slow  # a second small model build (~25 s, cached afterwards)
def test_main_loop_matches_cocotbs_main_loop(tmp_path):
    """Step for step the trace of cocotb's main loop around the delay-loop clock."""
    assert _trace(tmp_path, timing_clock=False) == _trace(tmp_path, timing_clock=True)

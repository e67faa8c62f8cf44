"""The rtl backend's speed where a SLAM loop needs it (issue 14, item 4), in one run.

    python -m bench.speed                       # all three figures
    python -m bench.speed --repeats 9 --slam-frames 40
    python -m bench.speed --skip dense36,slam6 --profile 30   # where the frame loop's CPU goes

1. n = 64, N = 13 on a LANES = 36 engine: the Coprocessor round trip (validation, socket,
   simulation, assembly) against ``conventional_augment`` (Civera's J P J', numpy/BLAS)
   on the same request. Target: below it.
2. A SLAM request, N = 613, n = 8 with Civera's zero dv columns 7..12, on the LANES = 6
   engine (the default profile's, ``ecp5-85f-l6``, placed and routed; LANES 1 would need
   about 5x the cycles), the zero columns skipped (DV_COLS): round trip
   against ``conventional_augment``, target below it and at most 33 ms (one 30 Hz frame).
3. The SLAM demo (``cov_accel_node.slam``, its EKF and the node's request handler and rtl
   backend in this process: the demo's ``--direct``) at ``--rate 30`` with the map full
   (the state grows to MAX_STATE = 613 and stays there, features deleted as they age):
   frames per second achieved over the full-map frames. Target: at least 25 Hz. Every
   answer is checked (the demo's own J P J' and bit for bit against block_augment), in a
   worker thread while the next request is out; the breakdown gives the frame loop's CPU
   per full-map frame (the EKF and the request's host side) and the checks' CPU.

Figures 1 and 2 are medians of ``--repeats`` runs after a warm-up, the two sides
alternated (with a 0.25 s pause after ``conventional_augment``, whose idle OpenBLAS threads
otherwise spin on the cores the simulator needs); every Coprocessor answer is checked bit
for bit against ``block_augment``. Each also prints where the round trip went: the host
side (this process: validation, input stream, socket, assembly), the simulator's CPU
(cycles x ns per cycle) and the simulator's wall time off a CPU (with the run-queue
time, Linux schedstat: waiting for a CPU on a loaded machine).
The machine's load average is printed: on a shared machine the absolute figures are
upper bounds of what a quiet one gives, the ratios are the same-run comparison.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import statistics
import sys
import time

import numpy as np

from cov_accel_node.heap import keep_freed_memory
from fpga_sim.coprocessor import Coprocessor
from fpga_sim.golden import block_augment
from fpga_sim.reference import conventional_augment
from fpga_sim.scenarios import bridge_job

FRAME_S = 1 / 30
BLAS_SETTLE_S = 0.25  # pause between conventional_augment and the Coprocessor (below)
SLAM_LANES = 6
SLAM_MAX_STATE = 613


def _exact(a: np.ndarray, b: np.ndarray) -> bool:
    return np.array_equal(a.view(np.uint64), b.view(np.uint64))


def run_queue_s(pid: int) -> float | None:
    """Seconds process ``pid`` has spent runnable but waiting for a CPU (Linux
    schedstat; None where it is not available)."""
    try:
        with open(f"/proc/{pid}/schedstat") as f:
            return int(f.read().split()[1]) / 1e9
    except (OSError, ValueError, IndexError):
        return None


def round_trip_case(title: str, cop: Coprocessor, job, repeats: int) -> dict:
    golden = block_augment(*job)
    conventional_augment(*job)
    result = cop.compute(*job)  # warm-ups
    t_conv, t_cop, runs, waits = [], [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        conventional_augment(*job)
        t_conv.append(time.perf_counter() - t0)
        # OpenBLAS's worker threads spin for a while after a call before they sleep: on
        # 2 cores they took the simulator's CPU and doubled the host side of the round
        # trip measured right after (53 ms against 20 ms at load 14). Let them sleep.
        time.sleep(BLAS_SETTLE_S)
        before = run_queue_s(result.simulator_pid), run_queue_s(os.getpid())
        result = cop.compute(*job)
        after = run_queue_s(result.simulator_pid), run_queue_s(os.getpid())
        runs.append(result)
        t_cop.append(result.wall_s)
        waits.append(tuple(b - a for a, b in zip(before, after, strict=True))
                     if None not in before + after else None)
        if not _exact(result.covariance, golden):
            raise SystemExit(f"{title}: the Coprocessor's answer differs from block_augment")
    conv, trip = statistics.median(t_conv), statistics.median(t_cop)
    r = runs[len(runs) // 2]
    # where the round trip goes: this process's work (validation, stream, socket, assembly),
    # the simulator's CPU, and the rest of the simulator's wall time (waiting for a CPU on a
    # loaded machine: the run-queue figure says how much of it that is)
    host = statistics.median(x.wall_s - x.sim_wall_s for x in runs)
    sim_cpu = statistics.median(x.sim_cpu_s for x in runs)
    sim_other = statistics.median(x.sim_wall_s - x.sim_cpu_s for x in runs)
    queue = host_queue = ""
    if all(w is not None for w in waits):
        sim_q, host_q = (statistics.median(w[i] for w in waits) for i in (0, 1))
        queue = f", {sim_q * 1e3:.1f} ms of it in the run queue"
        host_queue = f", {host_q * 1e3:.1f} ms of it waiting for a CPU"
    ns = r.sim_cpu_s / max(r.sim_cycles, 1) * 1e9
    print(f"{title}\n  round trip {trip * 1e3:.2f} ms (min {min(t_cop) * 1e3:.2f}), "
          f"conventional_augment {conv * 1e3:.2f} ms (min {min(t_conv) * 1e3:.2f}) -> "
          f"round trip / conventional = {trip / conv:.2f}; engine {r.total_cycles} cycles "
          f"({r.compute_cycles} compute), bit-identical\n"
          f"  medians: host side (validation, stream, socket, assembly) {host * 1e3:.2f} ms"
          f"{host_queue}, "
          f"simulator CPU {sim_cpu * 1e3:.2f} ms ({r.sim_cycles} simulated cycles at "
          f"{ns:.0f} ns), simulator not on a CPU {sim_other * 1e3:.2f} ms{queue}",
          flush=True)
    return {"trip_s": trip, "conv_s": conv, "ratio": trip / conv, "cycles": r.total_cycles,
            "host_s": host, "sim_cpu_s": sim_cpu, "sim_wait_s": sim_other, "ns_per_cycle": ns}


def _full_map(N: int, n: int) -> bool:
    return N + 6 * n >= SLAM_MAX_STATE - 6


def slam_demo_fps(frames: int, seed: int, profile: int = 0) -> dict:
    """The demo at 30 Hz, rtl backend at LANES 6; fps over the frames with the map full.
    ``profile``: print that many functions of a cProfile of the frame loop's thread over
    the full-map frames (its CPU clock: where the frame loop's CPU goes)."""
    from cov_accel_node.client import DirectCaller
    from cov_accel_node.slam.ekf import SlamConfig
    from cov_accel_node.slam.run import run_slam

    # a big first frame fills most of the map; 8 features a frame after that
    config = SlamConfig(frames=frames, features_per_frame=8, first_frame_features=64,
                        max_state=SLAM_MAX_STATE, seed=seed)
    answers: list[tuple[float, int, int, int]] = []  # (time, N, n, frame) per answer
    profiler = cProfile.Profile(time.thread_time) if profile else None

    def on_answer(frame, request, response):
        answers.append((time.monotonic(), int(request.state_dim), int(request.num_features),
                        frame))
        if profiler is not None and _full_map(*answers[-1][1:3]):
            # from the first full-map answer to the last answer (the frame loop's thread)
            (profiler.disable if frame == frames - 1 else profiler.enable)()

    # the rtl backend skips the zero columns (skip_zero_columns defaults to True)
    caller = DirectCaller("rtl", lanes=SLAM_LANES)
    try:
        stats = run_slam(config, caller, 30.0, True, None, on_answer)
    finally:
        if profiler is not None:
            profiler.disable()  # if the run ended early
        caller.close()
    full = [a for a in answers if _full_map(a[1], a[2])]
    if profiler is not None:
        _print_profile(profiler, profile, max(len(full) - 1, 1))
    times = [a[0] for a in full]
    fps = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else float("nan")
    # where a full-map frame goes: this thread's CPU (the filter, and the request's host
    # side: the direct caller runs the node's handler here), the checks of the answer (in
    # a worker thread, overlapping the next request: ``run_slam``'s overlap_checks)
    cpu = [stats["frame_cpu_s"][a[3]] for a in full if a[3] < len(stats["frame_cpu_s"])]
    frame_cpu = statistics.median(cpu) if cpu else float("nan")
    check_cpu = (statistics.median(stats["check_cpu_s"][-len(full):])
                 if stats["check_cpu_s"] and full else float("nan"))
    where = ("in a worker thread, overlapping the next request" if stats["checks_overlapped"]
             else "in the frame loop")
    print(f"SLAM demo, rtl backend LANES {SLAM_LANES}, --rate 30, map full "
          f"({len(full)} of {stats['frames']} frames at N + 6n = {SLAM_MAX_STATE}): "
          f"{fps:.1f} frames/s (target >= 25): a frame every {1e3 / fps:.0f} ms, of which "
          f"the request {stats['latency_p50_s'] * 1e3:.1f} ms (p50; p95 "
          f"{stats['latency_p95_s'] * 1e3:.1f} ms, all frames)\n"
          f"  medians per full-map frame: frame loop CPU {frame_cpu * 1e3:.1f} ms (EKF, "
          f"and the request's host side: the handler runs in this process), checks of "
          f"every answer (own J P J', block_augment) {check_cpu * 1e3:.1f} ms CPU {where}; "
          f"bit-for-bit vs block_augment "
          f"{stats['golden_compared'] - stats['golden_mismatches']}/{stats['golden_compared']};"
          f" {'OK' if stats['ok'] else 'NOT OK'}", flush=True)
    return {"fps": fps, "ok": stats["ok"], "full_frames": len(full), "frame_cpu_s": frame_cpu,
            "check_cpu_s": check_cpu}


def _print_profile(profiler: cProfile.Profile, count: int, frames: int) -> None:
    """The ``count`` functions with the most cumulative CPU, per frame."""
    out = io.StringIO()
    stats = pstats.Stats(profiler, stream=out)
    print(f"cProfile of the frame loop's thread, CPU clock, from one full-map answer to the "
          f"next, over {frames} frames (totals; divide by {frames} for a frame; the profiler "
          f"adds its own cost):")
    stats.sort_stats("cumulative").print_stats(count)
    print(out.getvalue().split("\n", 4)[-1].rstrip(), flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.speed", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--slam-frames", type=int, default=30)
    parser.add_argument("--seed", type=int, default=2014)
    parser.add_argument("--skip", default="", help="comma-separated cases to leave out: "
                        "dense36, slam6, demo")
    parser.add_argument("--profile", type=int, default=0, metavar="N",
                        help="print the N functions with the most CPU of the demo's frame "
                        "loop (cProfile over the full-map frames; slows the demo down)")
    args = parser.parse_args(argv)
    keep_freed_memory()  # as the demo: its 3 MB temporaries without fresh pages
    skip = set(filter(None, args.skip.split(",")))
    rng = np.random.default_rng(args.seed)
    how = "Coprocessor(skip_zero_columns=True)"
    quiet = {"log": lambda m: None}
    out = {}
    t0 = time.perf_counter()
    if "dense36" not in skip:
        with Coprocessor(lanes=36, timeout_s=120.0, **quiet) as cop:
            out["dense36"] = round_trip_case(
                "1. n = 64, N = 13, LANES 36 (all 13 dv columns)", cop,
                bridge_job(rng, 13, 64), args.repeats)
    if "slam6" not in skip:
        with Coprocessor(lanes=SLAM_LANES, timeout_s=120.0, skip_zero_columns=True,
                         **quiet) as cop:
            out["slam6"] = round_trip_case(
                f"2. SLAM request N = 613, n = 8, Civera's zero columns skipped ({how}), "
                f"LANES {SLAM_LANES}", cop, bridge_job(rng, 613, 8), args.repeats)
    if "demo" not in skip:
        out["demo"] = slam_demo_fps(args.slam_frames, args.seed, args.profile)
    if "demo" in out and "slam6" in out:
        # the frame loop waits for the simulator: on a quiet machine a full-map frame takes
        # at least their CPU in turn (the checks run on the other core meanwhile)
        floor = out["demo"]["frame_cpu_s"] + out["slam6"]["sim_cpu_s"]
        print(f"CPU floor of a full-map demo frame (the frame loop's CPU, then the simulator's "
              f"for the same request, case 2): {out['demo']['frame_cpu_s'] * 1e3:.1f} + "
              f"{out['slam6']['sim_cpu_s'] * 1e3:.1f} = {floor * 1e3:.1f} ms, at most "
              f"{1 / floor:.1f} frames/s on a quiet machine (an estimate, not a measurement)",
              flush=True)
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"\n({time.perf_counter() - t0:.0f} s; load average {load} on {os.cpu_count()} cores)")
    print("| figure | measured | target | met |")
    print("|---|---|---|---|")
    if "dense36" in out:
        d = out["dense36"]
        print(f"| n = 64, N = 13, LANES 36: round trip / conventional_augment | "
              f"{d['trip_s'] * 1e3:.1f} / {d['conv_s'] * 1e3:.1f} ms = {d['ratio']:.2f} | "
              f"< 1 | {d['ratio'] < 1} |")
    if "slam6" in out:
        d = out["slam6"]
        print(f"| N = 613, n = 8 sparse, LANES 6: round trip / conventional_augment | "
              f"{d['trip_s'] * 1e3:.1f} / {d['conv_s'] * 1e3:.1f} ms = {d['ratio']:.2f} | "
              f"< 1 | {d['ratio'] < 1} |")
        print(f"| N = 613, n = 8 sparse, LANES 6: round trip | {d['trip_s'] * 1e3:.1f} ms | "
              f"<= {FRAME_S * 1e3:.0f} ms | {d['trip_s'] <= FRAME_S} |")
    if "demo" in out:
        d = out["demo"]
        print(f"| SLAM demo, rtl, --rate 30, map full | {d['fps']:.1f} frames/s | >= 25 | "
              f"{d['fps'] >= 25} |")
    return 0 if out.get("demo", {"ok": True})["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())

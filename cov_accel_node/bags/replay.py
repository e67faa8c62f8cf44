"""Replay the ComputeCovariance requests of a bag and check every answer.

    cov_accel_replay BAG                      # through the running node
    cov_accel_replay BAG --direct --backend golden
    cov_accel_replay BAG --json

BAG is a rosbag2 folder (metadata.yaml + .mcap) or a single .mcap file holding service
events ``cov_accel_msgs/srv/ComputeCovariance_Event`` (as service introspection
publishes them and ``ros2 bag record --services`` records them) or plain
``cov_accel_msgs/srv/ComputeCovariance_Request`` messages. Everything read is checked
(``bags.bag_io``: MCAP magic, known schemas with the installed field layout, CDR decoded by
rclpy; ``fpga_sim.validation``: every request, and the shape of every recorded response)
before it is sent.

Each answer is compared with the recorded response:

* bit for bit when the recorded and the replaying backend are the same, or both are
  ``rtl`` / ``golden`` (bit-identical by design);
* otherwise within ``max |new - recorded| <= tol * max |recorded|`` (``--tolerance``,
  default 1e-12), which separates a float64 BLAS J P J' from the block form by orders of
  magnitude;
* a request recorded without a response (plain request messages) is compared with
  ``fpga_sim.block_augment`` (bit for bit for rtl / golden, else within the tolerance).

Writes its own timing MCAP (``--timing-log``; the node's ``AccelTiming`` of each answer on
``/cov_accel/timing`` and the client round trip on ``/cov_accel_replay/round_trip``) and
prints a summary, including the ``DV_COLS`` masks the answers ran with (``dv_cols``: answers
per mask; ``requests_with_skipped_columns``). Exit status: 0 when every request was answered
and matched, 1 on any mismatch or failed or invalid request, 2 when the bag cannot be read.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from cov_accel_node.bags.bag_io import BagError, read_service_records
from cov_accel_node.client import SERVICE, CovAccelClient, DirectCaller
from cov_accel_node.conversions import as_numpy
from cov_accel_node.timing_log import DEFAULT_TOPIC as TIMING_TOPIC
from cov_accel_node.timing_log import TimingLog
from fpga_sim import ValidationError, block_augment, validate_request

BIT_EXACT = frozenset({"rtl", "golden"})
DEFAULT_TOLERANCE = 1e-12
ROUND_TRIP_TOPIC = "/cov_accel_replay/round_trip"
FLOAT64_TYPE = "std_msgs/msg/Float64"
_array = as_numpy


def percentile(values, q) -> float:
    return float(np.percentile(values, q)) if len(values) else float("nan")


def validate_record(record) -> str:
    """'' when the recorded request (and response, if any) are valid, else why not."""
    req = record.request
    try:
        validate_request(int(req.state_dim), _array(req.p), int(req.num_features),
                         _array(req.dydxv), _array(req.dydhd), _array(req.padd))
    except ValidationError as exc:
        return f"recorded request is invalid: {exc}"
    resp = record.response
    if resp is not None and resp.success:
        side = int(req.state_dim) + 6 * int(req.num_features)
        if int(resp.state_dim) != side or len(resp.p) != side * side:
            return (f"recorded response has state_dim {resp.state_dim} and {len(resp.p)} "
                    f"values; the request implies {side} and {side * side}")
        if not np.isfinite(_array(resp.p)).all():
            return "recorded response holds non-finite values"
    return ""


def compare(new, recorded, request, new_backend: str, tolerance: float) -> tuple[bool, str, float]:
    """(match, how compared, max abs difference) of a new response against the recorded
    one, or against block_augment when nothing was recorded."""
    if recorded is not None and not recorded.success:
        same = not new.success
        return same, "recorded refusal", 0.0 if same else math.inf
    if not new.success:
        return False, "refused: " + str(new.message), math.inf
    got = _array(new.p)
    if recorded is not None:
        want = _array(recorded.p)
        old_backend = str(recorded.timing.backend)
        bitwise = new_backend == old_backend or {new_backend, old_backend} <= BIT_EXACT
        how = f"recorded {old_backend or '?'}"
    else:
        n, N = int(request.num_features), int(request.state_dim)
        want = block_augment(_array(request.p).reshape(N, N),
                             _array(request.dydxv).reshape(n, 6, 13),
                             _array(request.dydhd).reshape(n, 6, 3), _array(request.padd))
        want = want.reshape(-1)
        bitwise = new_backend in BIT_EXACT
        how = "block_augment"
    if got.shape != want.shape:
        return False, f"{how}: {got.size} values instead of {want.size}", math.inf
    diff = float(np.max(np.abs(got - want))) if got.size else 0.0
    if bitwise:
        same = bool(np.array_equal(got.view(np.uint64), want.view(np.uint64)))
        return same, how + ", bit for bit", diff
    scale = float(np.max(np.abs(want))) if want.size else 0.0
    return diff <= tolerance * scale, f"{how}, within {tolerance:g} x max|P|", diff


def open_timing_log(path: Path) -> TimingLog:
    """The replay's own timing MCAP: the node's AccelTiming of each answer and the
    client round trip (std_msgs/Float64) on ROUND_TRIP_TOPIC."""
    return TimingLog(path, TIMING_TOPIC, extra_topics={ROUND_TRIP_TOPIC: FLOAT64_TYPE})


def log_answer(log: TimingLog, timing, round_trip_s: float) -> None:
    from std_msgs.msg import Float64

    now = time.time_ns()
    log.write(timing, now)
    log.write_extra(ROUND_TRIP_TOPIC, Float64(data=round_trip_s), now)


def replay(records, caller, tolerance: float = DEFAULT_TOLERANCE, timing: TimingLog = None,
           progress=None) -> dict:
    """Send every record through ``caller``; returns the summary."""
    summary = {"records": len(records), "requests": 0, "answered": 0, "failed": 0,
               "invalid": 0, "mismatches": 0, "compared_bitwise": 0, "compared_tolerance": 0,
               "max_abs_difference": 0.0, "tolerance": tolerance, "recorded_backends": set(),
               "backends": set(), "compute_cycles": 0, "total_cycles": 0,
               "multiplications": 0, "fpga_time_s": 0.0, "link_time_s": 0.0,
               "device_time_s": 0.0, "clock_sources": set(), "dv_cols": {},
               "requests_with_skipped_columns": 0, "problems": []}
    latencies, service_walls = [], []
    total = len(records)
    for record in records:
        where = f"[{record.index + 1}/{total}]"
        req = record.request
        if record.response is not None and record.response.timing.backend:
            summary["recorded_backends"].add(str(record.response.timing.backend))
        problem = validate_record(record)
        if problem:
            summary["invalid"] += 1
            summary["problems"].append(f"record {record.index + 1}: {problem}")
            if progress:
                progress(f"{where} INVALID {problem}")
            continue
        summary["requests"] += 1
        try:
            response, latency = caller.call_request(req)
        except Exception as exc:  # timeout or transport failure
            summary["failed"] += 1
            summary["problems"].append(f"record {record.index + 1}: {exc}")
            if progress:
                progress(f"{where} FAILED {exc}")
            continue
        latencies.append(latency)
        t = response.timing
        backend = str(t.backend)
        if timing is not None:
            log_answer(timing, t, latency)
        if response.success:
            summary["answered"] += 1
            summary["backends"].add(backend)
            summary["compute_cycles"] += int(t.compute_cycles)
            summary["total_cycles"] += int(t.total_cycles)
            summary["multiplications"] += int(t.multiplications)
            summary["fpga_time_s"] += float(t.fpga_time_s)
            summary["link_time_s"] += float(t.link_time_s)
            summary["device_time_s"] += float(t.device_time_s)
            if t.clock_source:
                summary["clock_sources"].add(str(t.clock_source))
            # the DV_COLS each answer ran with: requests per mask, requests that skipped
            mask = f"0x{int(t.dv_cols):04x}"
            summary["dv_cols"][mask] = summary["dv_cols"].get(mask, 0) + 1
            summary["requests_with_skipped_columns"] += int(t.dv_cols_skipped) > 0
            service_walls.append(float(t.service_wall_s))
        elif record.response is None or record.response.success:
            summary["failed"] += 1
        same, how, diff = compare(response, record.response, req, backend, tolerance)
        if "bit for bit" in how:
            summary["compared_bitwise"] += 1
        elif "within" in how:
            summary["compared_tolerance"] += 1
        if math.isfinite(diff):
            summary["max_abs_difference"] = max(summary["max_abs_difference"], diff)
        if not same:
            summary["mismatches"] += 1
            summary["problems"].append(f"record {record.index + 1}: mismatch ({how}, "
                                       f"max |diff| {diff:.3g})")
        if progress:
            status = "ok" if same else "MISMATCH"
            progress(f"{where} N {req.state_dim:4d} n {req.num_features:2d} "
                     f"{latency * 1e3:8.1f} ms  dv_cols 0x{int(t.dv_cols):04x} "
                     f"({int(t.dv_cols_skipped)} skipped)  {status} ({how})")
    summary["recorded_backends"] = sorted(summary["recorded_backends"])
    summary["backends"] = sorted(summary["backends"])
    summary["clock_sources"] = sorted(summary["clock_sources"])
    summary["latency_p50_s"] = percentile(latencies, 50)
    summary["latency_p95_s"] = percentile(latencies, 95)
    summary["latency_max_s"] = max(latencies) if latencies else float("nan")
    summary["service_wall_p50_s"] = percentile(service_walls, 50)
    summary["ok"] = bool(summary["requests"] > 0 and summary["mismatches"] == 0
                         and summary["failed"] == 0 and summary["invalid"] == 0)
    return summary


def print_summary(s: dict, out=None) -> None:
    out = out or sys.stdout
    print(f"bag {s['bag']}: {s['records']} recorded calls "
          f"(recorded backend {','.join(s['recorded_backends']) or '-'}), replayed via "
          f"{s['transport']}", file=out)
    print(f"requests {s['requests']}, answered {s['answered']}, failed {s['failed']}, "
          f"invalid {s['invalid']}, mismatches {s['mismatches']} "
          f"({s['compared_bitwise']} compared bit for bit, {s['compared_tolerance']} within "
          f"{s['tolerance']:g} x max|P|; max |diff| {s['max_abs_difference']:.3g})", file=out)
    print(f"latency p50 {s['latency_p50_s'] * 1e3:.1f} ms, p95 {s['latency_p95_s'] * 1e3:.1f} ms, "
          f"max {s['latency_max_s'] * 1e3:.1f} ms (round trip); backend "
          f"{','.join(s['backends']) or '-'}", file=out)
    print(f"cycles {s['total_cycles']} total ({s['compute_cycles']} compute), "
          f"multiplications {s['multiplications']}, modeled FPGA time "
          f"{s['fpga_time_s'] * 1e3:.3f} ms + host link {s['link_time_s'] * 1e3:.3f} ms = "
          f"device time {s['device_time_s'] * 1e3:.3f} ms", file=out)
    masks = ", ".join(f"{mask} x {count}" for mask, count in sorted(s["dv_cols"].items()))
    print(f"dv columns (DV_COLS) the engine ran with: {masks or '-'} "
          f"({s['requests_with_skipped_columns']} answers with columns skipped)", file=out)
    for source in s["clock_sources"]:
        print(f"clock: {source}", file=out)
    print(f"timing log: {s['timing_log']}", file=out)
    for problem in s["problems"][:20]:
        print(f"  {problem}", file=out)
    print("OK" if s["ok"] else "NOT OK", file=out)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cov_accel_replay",
                                description="Replay the ComputeCovariance requests of a bag "
                                            "and compare each answer with the recording.")
    p.add_argument("bag", help="rosbag2 folder (metadata.yaml + .mcap) or an .mcap file")
    p.add_argument("--direct", action="store_true",
                   help="no ROS: compute with a backend in this process")
    p.add_argument("--backend", choices=("rtl", "golden", "conventional"), default="golden",
                   help="backend for --direct (default golden)")
    p.add_argument("--profile", default=None,
                   help="hardware profile for --direct (fpga_sim/profiles.json; default: the "
                        "default profile)")
    p.add_argument("--skip-zero-columns", action=argparse.BooleanOptionalAction, default=True,
                   help="--direct rtl: leave all-zero dv columns out of the engine's chains "
                        "(DV_COLS, the node's skip_zero_columns; bit-exact either way)")
    p.add_argument("--service", default=SERVICE)
    p.add_argument("--wait", type=float, default=30.0, help="seconds to wait for the service")
    p.add_argument("--timeout", type=float, default=120.0, help="seconds per request")
    p.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE,
                   help="relative tolerance when backends differ (default 1e-12)")
    p.add_argument("--timing-log", default=None,
                   help="path of the replay's timing MCAP (default: "
                        "cov_accel_replay_<bag>_<time>.mcap in the working directory; "
                        "'none' for no log)")
    p.add_argument("--limit", type=int, default=None, help="replay only the first N calls")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        records, counts = read_service_records(args.bag)
    except BagError as exc:
        print(f"cov_accel_replay: {exc}", file=sys.stderr)
        return 2
    if args.limit is not None:
        records = records[: args.limit]
    if not records:
        print(f"cov_accel_replay: {args.bag} holds no ComputeCovariance requests "
              f"({counts})", file=sys.stderr)
        return 1
    progress = None if args.quiet else (lambda text: print(text, file=sys.stderr, flush=True))
    timing = None
    if (args.timing_log or "").lower() != "none":
        path = Path(args.timing_log) if args.timing_log else Path.cwd() / (
            f"cov_accel_replay_{Path(args.bag).resolve().name}_"
            f"{time.strftime('%Y%m%d-%H%M%S')}_{os.getpid()}.mcap")
        timing = open_timing_log(path)
    try:
        if args.direct:
            try:
                caller = DirectCaller(args.backend, profile=args.profile,
                                      skip_zero_columns=args.skip_zero_columns)
            except ValueError as exc:  # an unknown profile
                print(f"cov_accel_replay: {exc}", file=sys.stderr)
                return 2
            try:
                summary = replay(records, caller, args.tolerance, timing, progress)
            finally:
                caller.close()
        else:
            import rclpy

            rclpy.init()
            caller = None
            try:
                caller = CovAccelClient("cov_accel_replay", args.service, timeout_s=args.timeout)
                if not caller.wait(args.wait):
                    print(f"cov_accel_replay: the service {args.service} is not available "
                          f"(start the node, or use --direct)", file=sys.stderr)
                    return 1
                summary = replay(records, caller, args.tolerance, timing, progress)
            finally:
                if caller is not None:
                    caller.close()
                rclpy.try_shutdown()
    finally:
        if timing is not None:
            timing.close()
    summary["bag"] = str(args.bag)
    summary["bag_counts"] = counts
    summary["transport"] = caller.description
    summary["timing_log"] = str(timing.path) if timing is not None else None
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True))
    else:
        print_summary(summary)
    return 0 if summary["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())

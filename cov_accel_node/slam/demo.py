"""A monocular EKF SLAM client of the ``cov_accel`` node, in the manner of Civera's
inverse-depth EKF (EKF_monoSLAM_1pRANSAC), on a simulated camera.

The camera (Civera's model, ``camera.Camera``) moves along a smooth trajectory through
a field of random 3D points. Each frame the filter

1. predicts the camera with the constant-velocity model (linear and angular
   acceleration noise, Civera's ``fv``), P_vv <- F P_vv F' + G Q G', P_vy <- F P_vy;
2. updates with up to ``--update-features`` re-observed map features (distorted pixel
   measurements with 1 px noise, chi-square gated), a standard EKF update of the whole
   state, then normalises the quaternion (with its Jacobian on P);
3. deletes map features (unseen longest first) so that the state after this frame's
   initialisation stays within ``--max-state`` (613), as Civera's ``delete_features``;
4. picks new image points, distorts them through the camera model, initialises them with
   ``inverse_depth.inverse_depth_features`` and asks the service to grow the covariance
   with its current P; it adopts the answer as its new P.

Every answer is checked against the client's own numpy J P J' (BLAS products of the
augmentation Jacobian, block by block; no code shared with the node) and, bit for bit,
against ``fpga_sim.block_augment`` when the node reports the rtl or golden backend.

    cov_accel_slam_demo                     # connect to a running node, or start one (rtl)
    cov_accel_slam_demo --node launch --backend golden --frames 20
    cov_accel_slam_demo --direct --backend golden --json
    cov_accel_slam_demo --record /tmp/slam_bag --png map.png

Each frame it publishes the map (``visualization_msgs/MarkerArray`` on
``/cov_accel_slam/map``: every feature's 3-sigma ellipsoid, the camera path, the camera)
and the camera pose (``geometry_msgs/PoseStamped`` on ``/cov_accel_slam/camera_pose``);
``--record DIR`` writes them, the service events and the timing into a rosbag2 bag, and
at the end it draws the map and the latency / cycles per frame into a PNG
(``slam.map_output``, ``slam.markers``, ``slam.plot``).

The filter is ``slam.ekf``, the world ``slam.world``, one run ``slam.run``; this module
is the command line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

from cov_accel_node.backends import rtl_available
from cov_accel_node.client import SERVICE, CovAccelClient, DirectCaller
from cov_accel_node.heap import keep_freed_memory
from cov_accel_node.node_process import NodeProcess, connect
from cov_accel_node.slam.ekf import SlamConfig
from cov_accel_node.slam.map_output import MapOutput
from cov_accel_node.slam.run import REL_TOL, run_slam
from fpga_sim.shapes import CAMERA_STATE, DEFAULT_MAX_N, DEFAULT_MAX_STATE, FEATURE_DIM

# -- command line ------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cov_accel_slam_demo",
        description="Monocular EKF SLAM feature initialisation through the cov_accel node "
                    "(simulated camera, Civera's inverse-depth model).")
    p.add_argument("--frames", type=int, default=50, help="sequence length (default 50)")
    p.add_argument("--rate", type=float, default=30.0,
                   help="frame rate in Hz, at most (0: as fast as answers come; default 30)")
    p.add_argument("--features", type=int, default=8,
                   help="new features per frame, n <= 64 (default 8)")
    p.add_argument("--first-features", type=int, default=None,
                   help="new features on the first frame (default: --features)")
    p.add_argument("--max-state", type=int, default=DEFAULT_MAX_STATE,
                   help="largest state dimension N after an initialisation (default 613)")
    p.add_argument("--update-features", type=int, default=12,
                   help="re-observed features per EKF update (0: no update; default 12)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--direct", action="store_true",
                   help="no ROS: run the node's handler and backend in this process")
    p.add_argument("--node", choices=("auto", "connect", "launch"), default="auto",
                   help="connect to a running node, launch one, or auto: connect if the "
                        "service appears within 3 s, else launch (default)")
    p.add_argument("--backend", choices=("auto", "rtl", "golden", "conventional"),
                   default="auto",
                   help="backend of a launched node or of --direct; auto (default): rtl, the "
                        "simulated FPGA, when fpga_sim.Coprocessor imports, else golden")
    p.add_argument("--timing-log", default=None,
                   help="timing log path of a launched node (default: in a temp folder)")
    p.add_argument("--service", default=SERVICE)
    p.add_argument("--timeout", type=float, default=300.0,
                   help="seconds to wait for the service (the rtl backend builds first)")
    p.add_argument("--no-golden-check", action="store_true",
                   help="skip the bit-for-bit comparison with fpga_sim.block_augment")
    p.add_argument("--record", metavar="DIR", default=None,
                   help="write a rosbag2 bag (MCAP) of the map, the camera pose, the service "
                        "events and the timing into the new folder DIR")
    p.add_argument("--png", default="cov_accel_slam.png",
                   help="end-of-run picture: top view of the map with its 3-sigma ellipses "
                        "and the camera path, latency and cycles per frame (default "
                        "cov_accel_slam.png; 'none': no picture)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no per-frame lines")
    return p


def config_from_args(args) -> SlamConfig:
    if not 1 <= args.features <= DEFAULT_MAX_N:
        raise SystemExit(f"--features must be between 1 and {DEFAULT_MAX_N}")
    if args.max_state < CAMERA_STATE + FEATURE_DIM:
        raise SystemExit("--max-state must leave room for at least one feature")
    return SlamConfig(frames=args.frames, features_per_frame=args.features,
                      first_frame_features=args.first_features, max_state=args.max_state,
                      update_features=args.update_features, seed=args.seed)


def print_summary(stats: dict, out=None) -> None:
    out = out or sys.stdout
    print(f"frames {stats['frames']}, requests {stats['requests']}, failed {stats['failed']}, "
          f"backend {','.join(stats['backends']) or '-'}", file=out)
    print(f"features initialised {stats['features_initialised']}, deleted "
          f"{stats['features_deleted']}, in the map {stats['map_features']}; max N "
          f"{stats['max_state_dim']} (final {stats['final_state_dim']}), max n "
          f"{stats['max_new_features']}; EKF updates used {stats['updates_used']} "
          f"observations", file=out)
    print(f"max |answer - own J P J'| {stats['max_abs_error']:.3e} (relative "
          f"{stats['max_rel_error']:.3e}, limit {REL_TOL:g}); bit-for-bit vs block_augment: "
          f"{stats['golden_compared'] - stats['golden_mismatches']}/"
          f"{stats['golden_compared']} identical", file=out)
    print(f"latency p50 {stats['latency_p50_s'] * 1e3:.1f} ms, p95 "
          f"{stats['latency_p95_s'] * 1e3:.1f} ms, max {stats['latency_max_s'] * 1e3:.1f} ms; "
          f"cycles {stats['total_cycles']} total ({stats['compute_cycles']} compute), "
          f"modeled FPGA time {stats['fpga_time_s'] * 1e3:.3f} ms", file=out)
    for failure in stats["failures"]:
        print(f"FAILED {failure}", file=out)
    print("OK" if stats["ok"] else "NOT OK", file=out)


def _custom_data(args, config) -> dict:
    slam_cfg = {k: v for k, v in asdict(config).items() if k != "camera"}
    return {"cov_accel.command": "cov_accel_slam_demo " + " ".join(sys.argv[1:]),
            "cov_accel.slam_config": json.dumps(slam_cfg, sort_keys=True)}


def _finish_png(output: MapOutput, args, stats: dict) -> None:
    if args.png.lower() == "none":
        return
    from cov_accel_node.slam.plot import write_png

    stats["png"] = str(write_png(output.history, args.png))


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    keep_freed_memory()  # the frame's 3 MB temporaries without fresh pages (heap.py)
    config = config_from_args(args)
    if args.record and Path(args.record).exists():
        raise SystemExit(f"--record {args.record}: it exists; a bag is never written over "
                         f"another")
    log = (lambda text: None) if (args.quiet or args.json) else (
        lambda text: print(text, file=sys.stderr, flush=True))
    node = None
    stats = None
    if args.backend == "auto":
        args.backend = "rtl" if rtl_available() else "golden"
        if args.backend != "rtl" and (args.direct or args.node != "connect"):
            print("note: fpga_sim.Coprocessor does not import, so the golden model "
                  "(bit-identical to the RTL) stands in for the simulated FPGA",
                  file=sys.stderr)
    if args.direct:
        caller = DirectCaller(args.backend)
        output = MapOutput(None, args.record, direct=True,
                           custom_data=_custom_data(args, config))
        try:
            stats = run_slam(config, caller, args.rate, not args.no_golden_check, log,
                             on_answer=output.on_answer, on_frame=output.on_frame)
        finally:
            caller.close()
            output.close()
        stats["transport"] = caller.description
        _finish_png(output, args, stats)
    else:
        import rclpy

        rclpy.init()
        caller = None
        try:
            caller = CovAccelClient("cov_accel_slam_demo", args.service)
            if args.node == "launch" or (args.node == "auto" and not caller.wait(3.0)):
                node = NodeProcess(args.backend, args.timing_log)
                print(f"starting cov_accel_node (backend {args.backend}); its log: "
                      f"{node.log_path}", file=sys.stderr, flush=True)
                node.start()
            connect(caller, node, args.timeout)
            output = MapOutput(caller.node, args.record,
                               custom_data=_custom_data(args, config))
            if args.record:  # let discovery match the event subscription first
                settle = time.monotonic() + 2.0
                while time.monotonic() < settle:
                    caller.spin_once(0.1)
            try:
                stats = run_slam(config, caller, args.rate, not args.no_golden_check, log,
                                 on_answer=output.on_answer, on_frame=output.on_frame)
            finally:
                output.close(spin=caller.spin_once,
                             expected_events=2 * stats["requests"] if stats else None)
            stats["transport"] = caller.description
            _finish_png(output, args, stats)
            if args.record:
                stats["service_events_recorded"] = output.events_seen
        finally:
            if caller is not None:
                caller.close()
            if node is not None:
                node.stop()
            rclpy.try_shutdown()
        if node is not None:
            stats["timing_log"] = str(node.timing_log)
    if args.record:
        stats["bag"] = args.record
    if args.json:
        print(json.dumps(stats, indent=2, sort_keys=True))
    else:
        print_summary(stats)
        if args.record:
            print(f"bag: {args.record} (map, camera pose, service events, timing)")
        if stats.get("png"):
            print(f"picture: {stats['png']}")
        if node is not None:
            print(f"timing log of the node: {node.timing_log}")
        else:
            print("timing log: written by the running node (its timing_log parameter)"
                  if not args.direct else "timing log: none (--direct)")
    return 0 if stats["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())

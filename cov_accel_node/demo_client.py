"""The main-job demo: send a few realistic feature initialisations to the running
``cov_accel`` node and check each answer.

Each request is a random SPD prior with ``m`` map features, Civera-like dydxv
(columns 7..12, v and w, zero) and Padd = diag(1, 1, 1). The answer must equal
``fpga_sim.block_augment`` bit for bit (golden and rtl backends) and agree with
``conventional_augment`` to 1e-12 relative. Prints a table of latency, cycles and
errors, then where the node writes its timing log. Exit status 0 only if every
answer is correct.

    cov_accel_demo_client [--jobs 0:1,0:8,5:16,0:64] [--seed 1]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import rclpy
from rcl_interfaces.srv import GetParameters

from cov_accel_node.client import CovAccelClient
from fpga_sim import block_augment, conventional_augment
from fpga_sim.scenarios import random_scenario

DEFAULT_JOBS = "0:1,0:3,5:4,0:8,5:16,0:64"
REL_TOL = 1e-12


def _parse_jobs(text: str) -> list[tuple[int, int]]:
    jobs = []
    for item in text.split(","):
        m, _, n = item.partition(":")
        jobs.append((int(m), int(n)))
    return jobs


def _node_parameters(client: CovAccelClient, names: list[str]) -> dict:
    """Ask the node for some of its parameters (empty dict if it does not answer)."""
    cli = client.node.create_client(GetParameters, "/cov_accel/get_parameters")
    try:
        if not cli.wait_for_service(timeout_sec=5.0):
            return {}
        future = cli.call_async(GetParameters.Request(names=names))
        client.executor.spin_until_future_complete(future, timeout_sec=5.0)
        if not future.done():
            return {}
        values = future.result().values
        out = {}
        for name, value in zip(names, values, strict=False):
            out[name] = (value.string_value or value.integer_value or value.double_value
                         or value.bool_value)
        return out
    finally:
        client.node.destroy_client(cli)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", default=DEFAULT_JOBS,
                        help=f"comma-separated m:n pairs (map features:new features); "
                             f"default {DEFAULT_JOBS}")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--wait", type=float, default=60.0,
                        help="seconds to wait for the service")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    rclpy.init()
    failures = 0
    try:
        client = CovAccelClient("cov_accel_demo_client")
        if not client.wait_for_service(args.wait):
            print(f"the service {client.client.srv_name} did not appear in {args.wait:g} s",
                  file=sys.stderr)
            return 2
        params = _node_parameters(client, ["backend", "timing_log"])
        backend = params.get("backend", "?")
        print(f"cov_accel backend: {backend}")
        print(f"{'m':>3} {'N':>4} {'n':>3} {'ok':<3} {'latency ms':>10} {'backend ms':>10} "
              f"{'cycles':>10} {'mults':>9} {'dv_cols':>7} {'skip':>4} {'fpga ms':>8} "
              f"{'bit-exact':<9} "
              f"{'rel err vs JPJ':>14}")
        for m, n in _parse_jobs(args.jobs):
            job = random_scenario(rng, m, n)
            response, matrix, elapsed = client.compute(job.P, job.dydxv, job.dydhd, job.padd,
                                                       frame_id="demo")
            t = response.timing
            if not response.success:
                failures += 1
                print(f"{m:>3} {job.state_dim:>4} {n:>3} NO  {elapsed * 1e3:>10.2f}  "
                      f"{response.message}")
                continue
            golden = block_augment(job.P, job.dydxv, job.dydhd, job.padd)
            reference = conventional_augment(job.P, job.dydxv, job.dydhd, job.padd)
            exact = bool(np.array_equal(matrix.view(np.uint64), golden.view(np.uint64)))
            rel = float(np.max(np.abs(matrix - reference)) / np.max(np.abs(reference)))
            ok = rel <= REL_TOL and (exact or t.backend == "conventional")
            failures += not ok
            print(f"{m:>3} {job.state_dim:>4} {n:>3} {'yes' if ok else 'NO':<3} "
                  f"{elapsed * 1e3:>10.2f} {t.backend_wall_s * 1e3:>10.2f} "
                  f"{t.total_cycles:>10} {t.multiplications:>9} {f'0x{t.dv_cols:04x}':>7} "
                  f"{t.dv_cols_skipped:>4} {t.fpga_time_s * 1e3:>8.3f} "
                  f"{'yes' if exact else 'no':<9} {rel:>14.2e}")
        log = params.get("timing_log")
        if log:
            print(f"timing log (one AccelTiming per request, MCAP, rosbag2 layout): {log}")
            print(f"  read it with: python -m cov_accel_node.timing_log {log}")
        client.close()
    finally:
        rclpy.try_shutdown()
    if failures:
        print(f"{failures} answer(s) wrong or refused", file=sys.stderr)
        return 1
    print("all answers correct")
    return 0


if __name__ == "__main__":
    sys.exit(main())

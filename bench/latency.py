"""End-to-end latency of the running ``cov_accel`` node: p50/p95 of the service
round trip next to the backend time, per number of new features, for N = 13.

    python -m bench.latency [--features 1,8,64] [--repeats 30]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import rclpy

from cov_accel_node.client import CovAccelClient
from fpga_sim.scenarios import random_scenario


def measure(client: CovAccelClient, n: int, repeats: int, map_features: int = 0,
            seed: int = 7) -> dict:
    rng = np.random.default_rng(seed)
    job = random_scenario(rng, map_features, n)
    client.compute(job.P, job.dydxv, job.dydhd, job.padd)  # warm-up
    round_trip, backend, service = [], [], []
    for _ in range(repeats):
        response, _, elapsed = client.compute(job.P, job.dydxv, job.dydhd, job.padd)
        if not response.success:
            raise RuntimeError(response.message)
        round_trip.append(elapsed)
        backend.append(response.timing.backend_wall_s)
        service.append(response.timing.service_wall_s)
    pct = np.percentile
    return {"n": n, "N": job.state_dim, "backend": response.timing.backend,
            "p50_ms": pct(round_trip, 50) * 1e3, "p95_ms": pct(round_trip, 95) * 1e3,
            "backend_p50_ms": pct(backend, 50) * 1e3,
            "service_p50_ms": pct(service, 50) * 1e3,
            "fpga_ms": response.timing.fpga_time_s * 1e3,
            "device_ms": response.timing.device_time_s * 1e3,
            "dv_cols": int(response.timing.dv_cols),  # DV_COLS the engine ran with
            "dv_cols_skipped": int(response.timing.dv_cols_skipped),
            "clock_source": response.timing.clock_source,
            "response_mb": len(response.p) * 8 / 1e6}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--features", default="1,8,64")
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--map-features", type=int, default=0)
    args = parser.parse_args(argv)
    rclpy.init()
    try:
        client = CovAccelClient("cov_accel_latency_bench")
        if not client.wait_for_service(60.0):
            print("service not available", file=sys.stderr)
            return 2
        print(f"{'backend':<12} {'N':>4} {'n':>3} {'p50 ms':>8} {'p95 ms':>8} "
              f"{'backend p50 ms':>14} {'in-node p50 ms':>14} {'fpga ms':>8} {'device ms':>9} "
              f"{'dv_cols':>7} {'skip':>4} {'resp MB':>8}")
        for n in (int(x) for x in args.features.split(",")):
            r = measure(client, n, args.repeats, args.map_features)
            cols = f"0x{r['dv_cols']:04x}"
            print(f"{r['backend']:<12} {r['N']:>4} {r['n']:>3} {r['p50_ms']:>8.2f} "
                  f"{r['p95_ms']:>8.2f} {r['backend_p50_ms']:>14.3f} "
                  f"{r['service_p50_ms']:>14.3f} {r['fpga_ms']:>8.3f} {r['device_ms']:>9.3f} "
                  f"{cols:>7} {r['dv_cols_skipped']:>4} "
                  f"{r['response_mb']:>8.3f}")
        print(f"clock: {r['clock_source']}")
        client.close()
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A client process for ``test_rel_dds_faults.py``: sends COUNT requests to SERVICE
(its ROS domain from the environment), prints ``SENT COUNT`` and, at the first
answer, ``ANSWERED k``; then, with ``--finish``, waits for all answers and exits 0,
else keeps spinning until the test kills it (it ends by itself after 120 s).

    python dds_client_worker.py SERVICE COUNT SEED M N [--finish]

(the job: M features already in the state, N = 13 + 6 M, and N new ones)
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from cov_accel_msgs.srv import ComputeCovariance

from cov_accel_node.client import CovAccelClient, ServiceTimeout
from cov_accel_node.conversions import fill_request
from fpga_sim.scenarios import random_scenario

LIFETIME_S = 120.0


def main() -> int:
    service, count, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    m, n = int(sys.argv[4]), int(sys.argv[5])
    finish = "--finish" in sys.argv[6:]
    rclpy.init()
    client = CovAccelClient(f"dds_worker_{seed}", service=service, timeout_s=30)
    try:
        if not client.wait(30):
            print("NO SERVICE", flush=True)
            return 2
        rng = np.random.default_rng(seed)
        job = random_scenario(rng, m, n)
        request = fill_request(ComputeCovariance.Request(), job.P, job.dydxv, job.dydhd,
                               job.padd)
        for attempt in range(3):  # the first answer after discovery can be lost
            try:
                client.call(request, timeout_s=10)
                break
            except ServiceTimeout:
                if attempt == 2:
                    raise
        futures = [client.call_async(request) for _ in range(count)]
        print(f"SENT {count}", flush=True)
        end = time.monotonic() + LIFETIME_S
        told = False
        while time.monotonic() < end:
            client.spin_once(0.01)
            done = sum(f.done() for f in futures)
            if done and not told:
                print(f"ANSWERED {done}", flush=True)
                told = True
            if finish and done == count:
                ok = sum(f.result().success for f in futures)
                print(f"DONE {ok}", flush=True)
                return 0 if ok == count else 1
        return 3
    finally:
        client.close()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())

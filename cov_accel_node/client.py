"""A small synchronous rclpy client of ``/cov_accel/compute_covariance``, shared by
the demo client, the latency benchmark and the tests.

Each ``CovAccelClient`` owns its node and a single-threaded executor, so several
clients can be driven from several threads of one process at once.
"""

from __future__ import annotations

import time

import rclpy
from cov_accel_msgs.srv import ComputeCovariance
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from cov_accel_node.conversions import fill_request, response_matrix

SERVICE = "/cov_accel/compute_covariance"


class ServiceTimeout(TimeoutError):
    pass


class CovAccelClient:
    def __init__(self, name: str = "cov_accel_client", service: str = SERVICE, context=None):
        self.node = rclpy.create_node(name, context=context)
        # depth 100: many requests may be in flight at once (see service_node.SERVICE_QOS)
        self.client = self.node.create_client(
            ComputeCovariance, service,
            qos_profile=QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def wait_for_service(self, timeout_s: float = 30.0) -> bool:
        return self.client.wait_for_service(timeout_sec=timeout_s)

    def call_async(self, request):
        return self.client.call_async(request)

    def call(self, request, timeout_s: float = 60.0):
        """Send ``request``; return ``(response, round_trip_s)``."""
        start = time.perf_counter()
        future = self.client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=timeout_s)
        elapsed = time.perf_counter() - start
        if not future.done():
            self.client.remove_pending_request(future)
            raise ServiceTimeout(f"no answer from {self.client.srv_name} in {timeout_s:g} s")
        return future.result(), elapsed

    def compute(self, P, dydxv, dydhd, padd, timeout_s: float = 60.0, frame_id: str = ""):
        """Send one job given as numpy arrays; return ``(response, matrix or None, s)``."""
        request = fill_request(ComputeCovariance.Request(), P, dydxv, dydhd, padd, frame_id)
        response, elapsed = self.call(request, timeout_s)
        matrix = response_matrix(response) if response.success else None
        return response, matrix, elapsed

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

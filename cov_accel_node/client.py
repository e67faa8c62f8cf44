"""The one client of ``/cov_accel/compute_covariance``, used by the demos, the replay,
the bag maker, the benchmarks and the tests.

* ``CovAccelClient``: a synchronous rclpy client. Each owns its node and a
  single-threaded executor, so several clients can be driven from several threads
  of one process at once (rclpy must be initialised).
* ``DirectCaller``: the node's request handler and a backend in this process, no
  ROS transport; it answers ``call_request`` the way the service does.
"""

from __future__ import annotations

import time

import rclpy
from cov_accel_msgs.srv import ComputeCovariance
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from cov_accel_node.conversions import fill_request, new_message, response_matrix

SERVICE = "/cov_accel/compute_covariance"


# At most this many requests of one client in flight (``call_async`` waits for answers
# beyond it): the node queues a bounded number of requests (max_queued_requests) and
# refuses the rest as busy; a polite client leaves room for the others.
MAX_IN_FLIGHT = 64

# The client sees the service ready once *it* has matched the service's request reader
# and response writer; the service may not yet have matched the client's response
# reader. rmw_fastrtps then waits 100 ms for it and drops the answer ("failed to send
# response (timeout)") - on a loaded machine the first call after discovery can hang.
# Spinning this long after the service first shows up lets discovery finish both ways.
DISCOVERY_SETTLE_S = 0.5


class ServiceTimeout(TimeoutError):
    pass


class CovAccelClient:
    def __init__(self, name: str = "cov_accel_client", service: str = SERVICE, context=None,
                 timeout_s: float = 120.0):
        self.node = rclpy.create_node(name, context=context)
        # keep-all (bounded by MAX_IN_FLIGHT of our own): with keep-last 100 a second
        # client lost 1 of 57 answers during another client's 5 x 1,000 burst, and none
        # with keep-all (cause not established: answers may reach every client's reader)
        self.client = self.node.create_client(
            ComputeCovariance, service,
            qos_profile=QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                   history=HistoryPolicy.KEEP_ALL))
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.timeout_s = timeout_s
        self.description = f"service {service}"
        self._in_flight: list = []
        self._settled = False

    def wait_for_service(self, timeout_s: float = 30.0) -> bool:
        fresh = self._fresh()
        if not self.client.wait_for_service(timeout_sec=timeout_s):
            return False
        if fresh:
            self._settle()
        return True

    def wait(self, timeout_s: float) -> bool:
        """``wait_for_service`` in half-second steps (a signal can end it between them)."""
        fresh = self._fresh()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.client.wait_for_service(timeout_sec=0.5):
                if fresh:
                    self._settle()
                return True
        return False

    def _fresh(self) -> bool:
        """True when the service is new to this client: never settled, or gone since."""
        return not self._settled or not self.client.service_is_ready()

    def _settle(self) -> None:
        """Give the service time to match our response reader (DISCOVERY_SETTLE_S)."""
        deadline = time.monotonic() + DISCOVERY_SETTLE_S
        while (left := deadline - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=left)
        self._settled = True

    def call_async(self, request):
        """Send ``request``; returns its future. With ``MAX_IN_FLIGHT`` unanswered
        already, first spins until one is answered (ServiceTimeout if none is within
        the client's timeout)."""
        self._in_flight = [f for f in self._in_flight if not f.done()]
        deadline = time.monotonic() + self.timeout_s
        while len(self._in_flight) >= MAX_IN_FLIGHT:
            if time.monotonic() > deadline:
                raise ServiceTimeout(f"{len(self._in_flight)} requests to "
                                     f"{self.client.srv_name} unanswered for "
                                     f"{self.timeout_s:g} s")
            self.executor.spin_once(timeout_sec=0.05)
            self._in_flight = [f for f in self._in_flight if not f.done()]
        future = self.client.call_async(request)
        self._in_flight.append(future)
        return future

    def forget(self, future) -> None:
        """Stop waiting for ``future`` (its answer will not come: the service went)."""
        self.client.remove_pending_request(future)
        if future in self._in_flight:
            self._in_flight.remove(future)

    def call(self, request, timeout_s: float | None = None):
        """Send ``request``; return ``(response, round_trip_s)``. ServiceTimeout when no
        answer comes within ``timeout_s`` (default: the client's)."""
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        start = time.perf_counter()
        future = self.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=timeout_s)
        elapsed = time.perf_counter() - start
        if not future.done():
            self.forget(future)
            raise ServiceTimeout(f"no answer from {self.client.srv_name} in {timeout_s:g} s")
        return future.result(), elapsed

    def call_request(self, request):
        """``call`` with the client's timeout (the interface ``DirectCaller`` shares)."""
        return self.call(request)

    def compute(self, P, dydxv, dydhd, padd, timeout_s: float = 60.0, frame_id: str = ""):
        """Send one job given as numpy arrays; return ``(response, matrix or None, s)``."""
        request = fill_request(new_message(ComputeCovariance.Request), P, dydxv, dydhd, padd,
                               frame_id)
        response, elapsed = self.call(request, timeout_s)
        matrix = response_matrix(response) if response.success else None
        return response, matrix, elapsed

    def spin_once(self, timeout_s: float = 0.0) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class DirectCaller:
    """The node's request handler and backend in this process, no ROS transport."""

    def __init__(self, backend: str, lanes: int | None = None, clock_hz: float | None = None,
                 profile: str | None = None, skip_zero_columns: bool = True):
        from cov_accel_node.backends import make_backend
        from cov_accel_node.handler import RequestHandler
        from fpga_sim import Limits

        # lanes and clock_hz left at None: the hardware profile's (None: the default one)
        self.backend = make_backend(backend, lanes=lanes, clock_hz=clock_hz, profile=profile,
                                    skip_zero_columns=skip_zero_columns)
        self.backend.start()
        self.handler = RequestHandler(self.backend, Limits())
        self._ids = 0
        self.description = f"direct ({backend} backend in this process)"

    def call_request(self, request):
        self._ids += 1
        response = new_message(ComputeCovariance.Response)  # takes the answer's buffer
        start = time.perf_counter()
        timing = self.handler.handle(request, response, self._ids)
        latency = time.perf_counter() - start
        response.timing = timing
        return response, latency

    def close(self):
        self.backend.close()

"""The ``cov_accel`` node: the ``~/compute_covariance`` service
(``cov_accel_msgs/srv/ComputeCovariance``) on the simulated FPGA coprocessor.

Start it with ``cov_accel_node --ros-args -p backend:=golden`` (console script) or
``ros2 run cov_accel cov_accel_node`` in a colcon install. The parameters are
declared read-only below, with their descriptions; see the README.

Threading: requests do not go through the executor. ``request_queue.RequestQueue``
takes every request from the service's DDS reader as it arrives into a bounded queue
(``max_queued_requests``, ``max_queued_mb``), refuses those beyond it at once with a
sentence, and its worker threads compute the queue in arrival order on the backend
(which serialises the jobs onto the coprocessor, or its pool). The executor serves the
parameter services and the /diagnostics timer, which stay responsive meanwhile.

Lifetime: the backend (the simulator process for ``rtl``) is started before the
service is offered and stopped after the executor has drained; SIGINT and SIGTERM
end the spin, close the MCAP timing log properly and stop the simulator. The node
handles the signals itself instead of rclpy: rclpy's handlers shut the context
down at once, under callbacks still running in executor threads, which crashed
the process now and then (exit -11). Here a signal only sets a flag; the context
is shut down after the executor has drained.
"""

from __future__ import annotations

import itertools
import math
import signal
import sys
import threading
import time

import rclpy
from cov_accel_msgs.msg import AccelTiming
from cov_accel_msgs.srv import ComputeCovariance
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.service_introspection import ServiceIntrospectionState
from rclpy.signals import SignalHandlerOptions

from cov_accel_node.backends import BACKENDS, make_backend
from cov_accel_node.conversions import new_message
from cov_accel_node.diagnostics import RESTART_WINDOW_S, CoprocessorDiagnostics, RequestStats
from cov_accel_node.handler import RequestHandler
from cov_accel_node.request_queue import IntakeGroup, RequestQueue
from cov_accel_node.timing_log import TIMING_QOS, TimingLog, default_log_path
from fpga_sim import Limits, profiles
from fpga_sim.shapes import CAMERA_STATE

NODE_NAME = "cov_accel"
INTROSPECTION = {
    "off": ServiceIntrospectionState.OFF,
    "metadata": ServiceIntrospectionState.METADATA,
    "contents": ServiceIntrospectionState.CONTENTS,
}
_LIMITS = Limits()
# Keep-all: DDS never overwrites a request the node has not taken yet (a keep-last
# reader drops the oldest without a word: the default keeps 10, and 100 lost the most of
# a 1,000-request burst); when the reader is full the client's writer is held back and
# resends. The node takes requests as they come (RequestQueue), so the reader stays
# nearly empty and the queue's bound is the memory bound. (The same profile makes the
# response writer keep an answer until the client has acknowledged it.)
SERVICE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_ALL)
# The system default (keep-last 1 under Fast DDS) drops service events of large
# jobs before `ros2 bag record --services` has taken them; keep 100 (keep-last: a slow
# recorder must not hold the service back).
INTROSPECTION_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                               history=HistoryPolicy.KEEP_LAST)
DIAGNOSTICS_PERIOD_S = 1.0  # the 1 Hz of diagnostic_updater, the convention of drivers
DIAGNOSTICS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST)


class ConfigurationError(ValueError):
    """A parameter value the node cannot run with."""


def _descriptor(name: str, kind, description: str) -> ParameterDescriptor:
    # YAML reads `introspection:=off` as the boolean false: let that parameter
    # take a bool too, and map it below
    dynamic = name == "introspection"
    return ParameterDescriptor(type=ParameterType.PARAMETER_NOT_SET if dynamic else kind,
                               description=description, read_only=True,
                               dynamic_typing=dynamic)


# name -> (default, type, description)
PARAMETERS = {
    "backend": ("rtl", ParameterType.PARAMETER_STRING,
                "Compute backend: 'rtl' (the Verilator simulation of the coprocessor, started "
                "with the node), 'golden' (the numpy model, bit-identical to the RTL) or "
                "'conventional' (Civera's sequential J P J', a float64 reference)."),
    "profile": ("", ParameterType.PARAMETER_STRING,
                "Hardware profile the times are modelled for (fpga_sim/profiles.json: device, "
                "LANES, clock and its source, host link). Default: the default profile of "
                "that table, whose clock is placed and routed."),
    "lanes": (0, ParameterType.PARAMETER_INTEGER,
              "Parallel binary64 multiply-accumulate lanes of the coprocessor (1, 6, 36, ...); "
              "0: the profile's LANES."),
    "clock_hz": (0.0, ParameterType.PARAMETER_DOUBLE,
                 "Coprocessor clock in Hz, overriding the profile's; 0: the profile's clock. "
                 "fpga_time_s = total_cycles / clock_hz."),
    "max_n": (_LIMITS.max_n, ParameterType.PARAMETER_INTEGER,
              "Largest number n of new features accepted in one request (the engine's "
              "MAX_N)."),
    "max_state": (_LIMITS.max_state, ParameterType.PARAMETER_INTEGER,
                  "Largest prior state dimension N (13 + 6 m) accepted (the engine's "
                  "MAX_STATE)."),
    "request_timeout_s": (10.0, ParameterType.PARAMETER_DOUBLE,
                          "Base reply timeout of a coprocessor job in seconds (rtl only), to "
                          "which the coprocessor adds an allowance per word moved and per "
                          "modelled cycle; a job over it is abandoned, the simulator "
                          "restarted, and the request answered success = false."),
    "pool_size": (1, ParameterType.PARAMETER_INTEGER,
                  "Number of simulator processes serving requests in parallel (rtl)."),
    "max_queued_requests": (500, ParameterType.PARAMETER_INTEGER,
                            "Requests taken and waiting to be computed at most; one beyond "
                            "it (or beyond max_queued_mb) is answered at once with success = "
                            "false and a sentence saying the node is busy, not computed."),
    "max_queued_mb": (256.0, ParameterType.PARAMETER_DOUBLE,
                      "Megabytes (2^20 bytes) of request arrays (p, dydxv, dydhd, padd) "
                      "waiting to be computed at most; an empty queue takes any request."),
    "skip_zero_columns": (True, ParameterType.PARAMETER_BOOL,
                          "rtl: leave each request's all-zero dv columns out of the engine's "
                          "L and F chains (DV_COLS; Civera's v, w columns: 7 of 13 kept), "
                          "bit-exact for the finite inputs validation admits; "
                          "timing.multiplications counts what the engine issued."),
    "validate": (False, ParameterType.PARAMETER_BOOL,
                 "Compare every result with conventional_augment (float64 J P J') and put "
                 "the max abs error in timing.max_abs_error (NaN when off). Costs O(N^3) "
                 "per feature."),
    "timing_log": ("", ParameterType.PARAMETER_STRING,
                   "Path of the MCAP timing log (rosbag2 layout, one AccelTiming per "
                   "request). Default: cov_accel_timing_<date-time>_<pid>.mcap in the "
                   "working directory; 'none' disables the log."),
    "publish_timing": (True, ParameterType.PARAMETER_BOOL,
                       "Publish each AccelTiming record on ~/timing (/cov_accel/timing)."),
    "introspection": ("contents", ParameterType.PARAMETER_STRING,
                      "Service introspection of ~/compute_covariance: 'off', 'metadata' or "
                      "'contents' (requests and responses on "
                      "/cov_accel/compute_covariance/_service_event, what "
                      "`ros2 bag record --services` captures)."),
    "diagnostics_restart_window_s": (
        RESTART_WINDOW_S, ParameterType.PARAMETER_DOUBLE,
        "The /diagnostics status stays WARN this many seconds after a simulator restart."),
}


class CovAccelNode(Node):
    """The node; ``close()`` releases the backend and the timing log."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.config = self._read_parameters()
        self.profile = profiles.get(self.config["profile"])
        given = self.config["clock_hz"] > 0
        # what the timing records' clock_source says (for the log and /diagnostics too)
        self.clock_source = profiles.clock_source(
            self.profile, self.config["clock_hz"] if given else None)
        # the lanes and clock the backend runs with (0 in the parameters: the profile's)
        self.lanes = self.config["lanes"] or self.profile.lanes
        self.clock_hz = self.config["clock_hz"] if given else self.profile.clock_hz
        self._request_ids = itertools.count(1)
        self._ids_lock = threading.Lock()
        self.backend = None
        self.timing_log = None
        self.service = None
        self.requests: RequestQueue | None = None
        self.start_thread: threading.Thread | None = None
        self.start_cancel = threading.Event()  # set: abandon a backend start (model build)
        self.request_stats = RequestStats()
        self.diagnostics = None

    # -- configuration -------------------------------------------------------------
    def _read_parameters(self) -> dict:
        values = {}
        for name, (default, kind, description) in PARAMETERS.items():
            if name == "timing_log":  # so that `ros2 param get` shows the real path
                default = str(default_log_path())
            elif name == "profile":  # and the default profile's name
                default = profiles.load().default_name
            self.declare_parameter(name, default, _descriptor(name, kind, description))
            values[name] = self.get_parameter(name).value
        if isinstance(values["introspection"], bool):  # `introspection:=off` in YAML
            values["introspection"] = "contents" if values["introspection"] else "off"
        if values["backend"] not in BACKENDS:
            raise ConfigurationError(
                f"backend is {values['backend']!r}; expected one of {', '.join(BACKENDS)}.")
        if values["introspection"] not in INTROSPECTION:
            raise ConfigurationError(
                f"introspection is {values['introspection']!r}; expected one of "
                f"{', '.join(INTROSPECTION)}.")
        for name in ("max_n", "max_state", "pool_size", "max_queued_requests"):
            if values[name] < 1:
                raise ConfigurationError(f"{name} is {values[name]}; it must be at least 1.")
        if values["lanes"] < 0:
            raise ConfigurationError(f"lanes is {values['lanes']}; it must be at least 1 "
                                     f"(or 0: the profile's LANES).")
        if values["max_state"] < CAMERA_STATE:
            raise ConfigurationError(
                f"max_state must be at least {CAMERA_STATE} (the camera state).")
        if not (values["request_timeout_s"] > 0 and math.isfinite(values["request_timeout_s"])):
            raise ConfigurationError(
                f"request_timeout_s is {values['request_timeout_s']}; it must be positive.")
        if not (values["max_queued_mb"] > 0 and math.isfinite(values["max_queued_mb"])):
            raise ConfigurationError(
                f"max_queued_mb is {values['max_queued_mb']}; it must be positive.")
        if not (values["clock_hz"] >= 0 and math.isfinite(values["clock_hz"])):
            raise ConfigurationError(f"clock_hz is {values['clock_hz']}; it must be positive "
                                     f"(or 0: the profile's clock).")
        try:
            profiles.get(values["profile"])
        except ValueError as exc:
            raise ConfigurationError(str(exc)) from None
        if not (values["diagnostics_restart_window_s"] > 0
                and math.isfinite(values["diagnostics_restart_window_s"])):
            raise ConfigurationError("diagnostics_restart_window_s must be positive.")
        if values["timing_log"] == "":
            values["timing_log"] = str(default_log_path())
        return values

    @property
    def limits(self) -> Limits:
        return Limits(max_n=self.config["max_n"], max_state=self.config["max_state"])

    # -- start-up ------------------------------------------------------------------
    def start_backend(self) -> None:
        """Create and start the backend (builds and launches the simulator for rtl).
        Blocking; ``main`` runs it in a thread and sets ``start_cancel`` on a signal."""
        cfg = self.config
        logger = self.get_logger()
        profile = self.profile
        lanes = cfg["lanes"] or profile.lanes
        clock_hz = cfg["clock_hz"] or profile.clock_hz
        logger.info(f"profile {profile.name}: {profile.device}, LANES {profile.lanes}, "
                    f"{profile.clock_hz / 1e6:g} MHz ({profile.clock_kind}), host link "
                    f"{profile.link.describe()}")
        lanes_from = ("the lanes parameter, not the profile's "
                      f"{profile.lanes}" if cfg["lanes"] else "the profile")
        clock_from = (f"the clock_hz parameter, which overrides the profile's "
                      f"{profile.clock_hz / 1e6:g} MHz" if cfg["clock_hz"] else
                      f"the profile: {profile.clock_source}")
        logger.info(f"starting the {cfg['backend']} backend ({lanes} lanes from {lanes_from}; "
                    f"{clock_hz / 1e6:g} MHz from {clock_from})")
        self.backend = make_backend(cfg["backend"], lanes=cfg["lanes"] or None,
                                    clock_hz=cfg["clock_hz"] or None, limits=self.limits,
                                    timeout_s=cfg["request_timeout_s"],
                                    pool_size=cfg["pool_size"],
                                    log=lambda text: self._say(str(text)), profile=profile,
                                    warn=lambda text: self._say(str(text), warning=True),
                                    skip_zero_columns=cfg["skip_zero_columns"])
        self.backend.start(self.start_cancel)
        logger.info(f"{cfg['backend']} backend ready")

    def offer_service(self) -> None:
        """Open the timing log, create the publisher and the service."""
        cfg = self.config
        if cfg["timing_log"].lower() != "none":
            try:
                self.timing_log = TimingLog(cfg["timing_log"],
                                            topic=self.resolve_topic_name("~/timing"),
                                            notify=lambda text: self._say(text, warning=True))
            except OSError as exc:  # unwritable path, full disk: serve without the file
                self.get_logger().error(
                    f"the timing log {cfg['timing_log']} cannot be written ({exc}); serving "
                    f"without it (each response still carries its timing record)")
            else:
                self.get_logger().info(f"timing log: {self.timing_log.path.resolve()}")
        else:
            self.get_logger().info("timing log disabled (timing_log:=none)")
        self.timing_pub = None
        if cfg["publish_timing"]:
            self.timing_pub = self.create_publisher(
                AccelTiming, "~/timing", TIMING_QOS)
        self.handler = RequestHandler(self.backend, self.limits, validate=cfg["validate"])
        self.service = self.create_service(ComputeCovariance, "~/compute_covariance",
                                           _served_by_the_queue, qos_profile=SERVICE_QOS,
                                           callback_group=IntakeGroup())
        self.service.configure_introspection(self.get_clock(), INTROSPECTION_QOS,
                                             INTROSPECTION[cfg["introspection"]])
        self.requests = RequestQueue(
            self.service, self.context, answer=self._answer, refuse=self._refuse,
            next_id=self._next_request_id, max_requests=cfg["max_queued_requests"],
            max_bytes=int(cfg["max_queued_mb"] * 2**20),
            workers=max(2, cfg["pool_size"] + 1), log=self._say)
        self.requests.start()
        self.get_logger().info(
            f"serving {self.service.service_name} (backend {cfg['backend']}, "
            f"introspection {cfg['introspection']}, validate {cfg['validate']})")
        self._start_diagnostics()

    # -- /diagnostics --------------------------------------------------------------
    def _start_diagnostics(self) -> None:
        """One DiagnosticStatus for the coprocessor on /diagnostics at 1 Hz (the level
        logic is cov_accel_node.diagnostics); its own callback group so that a long job
        does not delay it."""
        cfg = self.config
        log = str(self.timing_log.path.resolve()) if self.timing_log is not None else "none"
        self.diagnostics = CoprocessorDiagnostics(self.clock_source, log,
                                                  cfg["diagnostics_restart_window_s"])
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics",
                                                     DIAGNOSTICS_QOS)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self.publish_diagnostics,
                          callback_group=MutuallyExclusiveCallbackGroup())
        self.publish_diagnostics()

    def publish_diagnostics(self) -> None:
        backend, cfg = self.backend, self.config
        health = backend.health() if backend is not None else None
        status = self.diagnostics.status(health, self.request_stats, time.monotonic(),
                                         cfg["backend"], self.lanes, self.clock_hz)
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [DiagnosticStatus(
            level=bytes([status.level]), name=f"{self.get_name()}: coprocessor",
            message=status.message,
            hardware_id=f"cov_accel {cfg['backend']} {self.lanes} lanes",
            values=[KeyValue(key=k, value=v) for k, v in status.values])]
        self.diagnostics_pub.publish(msg)

    # -- requests (RequestQueue's threads call these) --------------------------------
    def _next_request_id(self) -> int:
        with self._ids_lock:
            return next(self._request_ids)

    def _answer(self, request, request_id: int):
        """Compute one request; its response (never raises)."""
        response = new_message(ComputeCovariance.Response)  # takes the answer's buffer
        try:
            timing = self.handler.handle(request, response, request_id)
            timing.header.stamp = self.get_clock().now().to_msg()
            response.timing = timing
        except Exception as exc:  # the handler catches everything; belt and braces
            response.success = False
            response.message = f"internal error: {exc!r}"
            self.request_stats.record(False, None)
            return response
        self.request_stats.record(response.success, timing.service_wall_s, timing.dv_cols)
        if not response.success:
            self._say(f"request {request_id} refused: {response.message}", warning=True)
        self._record(timing, request_id)
        return response

    def _refuse(self, request, request_id: int, message: str):
        """The answer to a request that is not computed (queue full, node stopping)."""
        response = new_message(ComputeCovariance.Response)
        try:
            timing = self.handler.refuse(request, response, request_id, message)
            timing.header.stamp = self.get_clock().now().to_msg()
            response.timing = timing
        except Exception as exc:  # belt and braces
            response.success = False
            response.message = message
            self._say(f"request {request_id}: building its refusal failed: {exc!r}",
                      error=True)
            return response
        self.request_stats.record(False, None)
        # one line a second at most: a burst beyond the queue refuses hundreds at once
        if self.context.ok():
            self.get_logger().warning(f"request {request_id} refused: {message}",
                                      throttle_duration_sec=1.0)
        self._record(timing, request_id)
        return response

    def _record(self, timing, request_id: int) -> None:
        try:
            if self.timing_pub is not None and self.context.ok():
                self.timing_pub.publish(timing)
            if self.timing_log is not None:
                self.timing_log.write(timing)
        except Exception as exc:  # a full disk must not cost the caller the answer
            self._say(f"could not record timing of request {request_id}: {exc}", error=True)

    def stop_requests(self) -> None:
        """Take no more requests; refuse the queued ones (not computed), finish the jobs
        being computed. Before the backend and the log close."""
        requests, self.requests = self.requests, None
        if requests is None:
            return
        refused = requests.stop()
        if refused:
            self._say(f"stopping: {refused} queued requests refused, not computed")

    # -- shutdown ------------------------------------------------------------------
    def _say(self, text: str, error: bool = False, warning: bool = False) -> None:
        """Log, also after a signal shut the context down (rosout is gone then)."""
        level = "ERROR" if error else "WARN" if warning else "INFO"
        # (rclpy refuses one call site logging at several severities: one call per level)
        if self.context.ok() and error:
            self.get_logger().error(text)
        elif self.context.ok() and warning:
            self.get_logger().warning(text)
        elif self.context.ok():
            self.get_logger().info(text)
        else:
            print(f"[{level}] [{NODE_NAME}]: {text}", file=sys.stderr, flush=True)

    def close(self) -> None:
        """Stop the request queue and the backend and close the log; safe to call more
        than once."""
        self.stop_requests()
        backend, self.backend = self.backend, None
        starting = self.start_thread is not None and self.start_thread.is_alive()
        if backend is not None and not starting:  # (a stuck start holds the backend)
            try:
                backend.close()
            except Exception as exc:
                self._say(f"stopping the backend failed: {exc}", error=True)
        log, self.timing_log = self.timing_log, None
        if log is not None:
            try:
                log.close()
            except OSError as exc:  # e.g. the disk filled up
                self._say(f"the timing log {log.path} could not be finished ({exc}); its "
                          f"{log.records} records are readable, and `python -m "
                          f"cov_accel_node.timing_log {log.path} --recover OUT.mcap` rebuilds "
                          f"a finished file", error=True)
            else:
                self._say(f"timing log closed: {log.path} ({log.records} records)")


def _served_by_the_queue(request, response):
    """The service's callback, which the executor never runs (IntakeGroup)."""
    raise RuntimeError("the compute_covariance service is served by RequestQueue")


def _install_stop_handlers() -> threading.Event:
    """SIGINT and SIGTERM set the returned event (and nothing else)."""
    stop = threading.Event()

    def request_stop(signum, frame):
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, request_stop)
    return stop


def _start_interruptibly(node: CovAccelNode, stop: threading.Event) -> bool:
    """Run ``node.start_backend`` in a thread, so SIGINT/SIGTERM can abandon a long
    model build: the build ends its own processes when cancelled, so none outlives the
    node. True when the backend started."""
    errors = []

    def run():
        try:
            node.start_backend()
        except BaseException as exc:  # reported by the main thread
            errors.append(exc)

    thread = threading.Thread(target=run, name="cov_accel-start", daemon=True)
    node.start_thread = thread
    thread.start()
    try:
        while thread.is_alive():
            thread.join(0.1)
            if stop.is_set():
                raise KeyboardInterrupt
    except KeyboardInterrupt:  # a signal
        node._say("shutdown requested while the backend was starting: stopping it")
        node.start_cancel.set()
        thread.join(30.0)
        if thread.is_alive():
            node._say("the backend start did not end within 30 s", error=True)
        return False
    if errors:
        raise errors[0]
    return True


def main(args=None) -> int:
    stop = _install_stop_handlers()  # before rclpy.init: no window without a handler
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    context = rclpy.get_default_context()
    node = None
    executor = None
    status = 0
    try:
        node = CovAccelNode()
        if _start_interruptibly(node, stop):
            node.offer_service()
            # parameter services and the /diagnostics timer (requests: node.requests)
            executor = MultiThreadedExecutor(num_threads=2)
            executor.add_node(node)
            # spin_once with a short timeout: the signal handler runs between calls
            while not stop.is_set() and context.ok():
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:
        if not stop.is_set():
            print(f"[cov_accel] fatal: {exc}", file=sys.stderr, flush=True)
            status = 1
        else:  # a signal arrived while the node was being set up: a normal stop
            print(f"[cov_accel] stopped during set-up ({exc})", file=sys.stderr, flush=True)
    finally:
        if node is not None:
            node.stop_requests()
        if executor is not None:
            executor.shutdown(timeout_sec=30.0)
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv))

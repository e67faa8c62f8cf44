"""The node's request path: every request is taken from the service's DDS reader as soon
as it arrives, into a bounded queue; requests beyond the bound are answered at once with
a refusal; worker threads compute the queue in arrival order and send the answers.

Why not the executor's service callback: rclpy takes a request only when an executor
thread is free to run the callback to its end, so while every thread waits on the
coprocessor the requests stay in DDS, and a keep-last reader drops the oldest of them
without a word (a raw 1,000-request burst: 112 reached the node). Here the executor
never runs the service (``IntakeGroup``); one intake thread waits on it with a wait set
of its own and takes everything that is there, so what reaches the node is either
queued (then answered) or refused with a sentence, and the queue's bound is the node's
memory bound for requests waiting. With keep-all history on the service (SERVICE_QOS)
DDS itself never overwrites a request between two takes.
"""

from __future__ import annotations

import collections
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from rclpy.callback_groups import CallbackGroup
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from cov_accel_node.answer_sender import RESEND_FOR_S, send_answer

WAIT_TIMEOUT_NS = 500_000_000  # the intake thread looks at its stop flag this often
STOPPING = ("the node is stopping (SIGINT or SIGTERM): this request was not computed; "
            "send it again when the node is back.")
# At a stop the node stays this long after its last answer before it destroys the
# service, so that DDS delivers the answers still in the writer's send queue (a process
# that exits at once loses them: a full-map answer is 3.5 MB, and in a test 16 of 19
# computed answers never reached the client). rclpy has no wait-for-acknowledgement for
# a service's answers, hence a time.
STOP_LINGER_S = 3.0
STOP_RESEND_S = 1.0  # at a stop, how long an answer waits for its client's discovery


class IntakeGroup(CallbackGroup):
    """A callback group whose entities the executor never runs: the service in it is
    served by ``RequestQueue``'s intake thread instead."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def request_bytes(request) -> int:
    """The memory a taken request holds in its float64 arrays (what the queue bounds)."""
    return 8 * (len(request.p) + len(request.dydxv) + len(request.dydhd) + len(request.padd))


@dataclass
class Queued:
    request: object
    header: object
    request_id: int
    size: int
    taken_s: float


class RequestQueue:
    """Takes the requests of ``service`` (created in an ``IntakeGroup``) as they come.

    * ``admit(request, request_id)`` of the node is not asked: the queue admits a request
      while it holds fewer than ``max_requests`` and at most ``max_bytes`` with it (an
      empty queue admits any request, so that every valid one can be served);
    * ``refuse(request, request_id, message)`` builds the answer of a request beyond the
      bound (sent at once); ``answer(request, request_id)`` computes one (in a worker);
    * ``next_id()`` numbers requests in arrival order (refused ones too).
    """

    def __init__(self, service, context, answer: Callable, refuse: Callable,
                 next_id: Callable[[], int], max_requests: int, max_bytes: int,
                 workers: int, log: Callable[..., None]):
        self.service = service
        self.context = context
        self.answer = answer
        self.refuse = refuse
        self.next_id = next_id
        self.max_requests = max_requests
        self.max_bytes = max_bytes
        self.log = log
        self._queue: collections.deque[Queued] = collections.deque()
        self._queued_bytes = 0
        self._cond = threading.Condition()
        self._stopping = False
        self._last_send = -math.inf  # time.monotonic() of the last answer sent
        self.taken = 0
        self.refused_full = 0
        self.peak_requests = 0
        self.peak_bytes = 0
        self._wake = GuardCondition(None, None, context=context)
        self._intake = threading.Thread(target=self._take_loop, name="cov_accel-intake",
                                        daemon=True)
        self._workers = [threading.Thread(target=self._work_loop, name=f"cov_accel-worker{k}",
                                          daemon=True) for k in range(workers)]

    def start(self) -> None:
        self._intake.start()
        for worker in self._workers:
            worker.start()

    def depth(self) -> tuple[int, int]:
        """(requests, bytes) waiting now."""
        with self._cond:
            return len(self._queue), self._queued_bytes

    # -- intake ----------------------------------------------------------------------
    def _take_loop(self) -> None:
        srv_type = self.service.srv_type
        while not self._stopping:
            try:
                with self.service.handle, self._wake.handle, self.context.handle:
                    wait_set = _rclpy.WaitSet(0, 1, 0, 0, 1, 0, self.context.handle)
                    wait_set.clear_entities()
                    wait_set.add_service(self.service.handle)
                    wait_set.add_guard_condition(self._wake.handle)
                    wait_set.wait(WAIT_TIMEOUT_NS)
                    if self._stopping:
                        return
                    while True:  # everything there is, not one per wake-up
                        request, header = self.service.handle.service_take_request(
                            srv_type.Request)
                        if header is None:
                            break
                        self._admit(request, header)
            except Exception as exc:  # the context ended under us (shutdown), or a bug
                if self._stopping or not self.context.ok():
                    return
                self.log(f"taking requests failed: {exc!r}; trying again", error=True)
                time.sleep(0.1)

    def _admit(self, request, header) -> None:
        request_id = self.next_id()
        size = request_bytes(request)
        self.taken += 1
        with self._cond:
            held, held_bytes = len(self._queue), self._queued_bytes
            room = held == 0 or (held < self.max_requests
                                 and held_bytes + size <= self.max_bytes)
            stopping = self._stopping
            if room and not stopping:
                self._queue.append(Queued(request, header, request_id, size, time.monotonic()))
                self._queued_bytes += size
                self.peak_requests = max(self.peak_requests, len(self._queue))
                self.peak_bytes = max(self.peak_bytes, self._queued_bytes)
                self._cond.notify()
                return
        if stopping:
            self._send(header, request_id, self.refuse(request, request_id, STOPPING))
            return
        self.refused_full += 1
        self._send(header, request_id, self.refuse(
            request, request_id,
            f"the node is busy: {held} requests ({held_bytes / 2**20:.1f} MB) already wait "
            f"to be computed, its limit (max_queued_requests {self.max_requests}, "
            f"max_queued_mb {self.max_bytes / 2**20:g}); this request was not computed: "
            f"send it again when fewer are in flight."))

    # -- workers ---------------------------------------------------------------------
    def _work_loop(self) -> None:
        while True:
            with self._cond:
                while not self._queue and not self._stopping:
                    self._cond.wait()
                if not self._queue:
                    return
                item = self._queue.popleft()
                self._queued_bytes -= item.size
            response = self.answer(item.request, item.request_id)
            item.request = None  # (its arrays can go before the answer is sent)
            self._send(item.header, item.request_id, response)

    def _send(self, header, request_id: int, response) -> None:
        # a client not yet discovered gets its answer when it is (answer_sender); at a
        # stop the node does not wait that long for one
        resend_for_s = STOP_RESEND_S if self._stopping else RESEND_FOR_S
        try:
            attempts = send_answer(self.service, response, header, resend_for_s)
            self._last_send = time.monotonic()
        except TimeoutError as exc:
            self.log(f"could not send the answer to request {request_id}: {exc}", error=True)
            return
        except Exception as exc:  # the node is going down
            self.log(f"could not send the answer to request {request_id}: {exc!r}",
                     error=True)
            return
        if attempts > 1:
            self.log(f"the answer to request {request_id} was sent on attempt {attempts}: "
                     f"its client had not been discovered yet", warning=True)

    # -- shutdown --------------------------------------------------------------------
    def stop(self, timeout_s: float = 30.0) -> int:
        """Take no more requests, refuse the queued ones (``STOPPING``: not computed), let
        the workers finish the jobs they are on, give DDS ``STOP_LINGER_S`` after the last
        answer to deliver the answers; returns how many queued requests were refused."""
        with self._cond:
            self._stopping = True
            left = list(self._queue)
            self._queue.clear()
            self._queued_bytes = 0
            self._cond.notify_all()
        try:
            self._wake.trigger()
        except Exception:  # the context is gone: the intake thread ends at its timeout
            pass
        for item in left:
            self._send(item.header, item.request_id,
                       self.refuse(item.request, item.request_id, STOPPING))
        deadline = time.monotonic() + timeout_s
        for thread in [self._intake, *self._workers]:
            if thread.is_alive():
                thread.join(max(0.0, deadline - time.monotonic()))
        time.sleep(max(0.0, min(self._last_send + STOP_LINGER_S - time.monotonic(),
                                STOP_LINGER_S)))
        self._wake.destroy()
        return len(left)

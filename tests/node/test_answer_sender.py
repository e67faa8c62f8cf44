"""answer_sender: an answer that rmw drops because the client's response reader is not
matched yet (rclpy's "failed to send response (timeout)" warning) is sent again."""

from __future__ import annotations

import threading
import warnings

import pytest

from cov_accel_node import answer_sender
from cov_accel_node.answer_sender import SEND_TIMEOUT_WARNING, send_answer, send_once

# what rclpy's service.cpp warns with when rcl_send_response returns RCL_RET_TIMEOUT
DROPPED = (f"{SEND_TIMEOUT_WARNING}: client will not receive response, "
           f"at ./src/rmw_response.cpp:153")


class FlakyService:
    """A service whose writer matches the client's reader only at send ``matched_at``:
    the sends before warn like rclpy and deliver nothing."""

    def __init__(self, matched_at: int):
        self.matched_at = matched_at
        self.attempts = 0
        self.delivered = []

    def send_response(self, response, header):
        self.attempts += 1
        if self.attempts < self.matched_at:
            warnings.warn(DROPPED, RuntimeWarning, stacklevel=2)
            return
        self.delivered.append((response, header))


@pytest.fixture
def shown(monkeypatch):
    """Every warning that reaches the process's warning display (not swallowed)."""
    seen = []
    monkeypatch.setattr(warnings, "showwarning",
                        lambda message, *args, **kwargs: seen.append(str(message)))
    monkeypatch.setattr(warnings, "filters", list(warnings.filters))
    return seen


def test_dropped_answer_is_sent_again(shown):
    service = FlakyService(matched_at=4)
    assert send_answer(service, "answer", "header") == 4
    assert service.delivered == [("answer", "header")]
    assert shown == []  # the drops were seen by the sender, not printed


def test_every_drop_is_seen_not_only_the_first(shown):
    # Python's default filter shows a warning once per source line: the sender must see
    # the second and later drops of the same line too
    for _ in range(3):
        service = FlakyService(matched_at=3)
        assert send_answer(service, "a", "h") == 3


def test_answer_never_matched_times_out(shown):
    service = FlakyService(matched_at=10**9)
    with pytest.raises(TimeoutError, match="not discovered within 0.3 s"):
        send_answer(service, "a", "h", resend_for_s=0.3)
    assert service.attempts >= 2 and service.delivered == []


def test_other_warnings_still_shown(shown):
    send_once(FlakyService(matched_at=1), "a", "h")  # installs the hook
    warnings.warn("something else", RuntimeWarning, stacklevel=1)
    # the same text outside a send (not ours to take) is shown as well
    warnings.warn(DROPPED, RuntimeWarning, stacklevel=1)
    assert shown == ["something else", DROPPED]


def test_drops_are_per_thread(shown):
    """A drop in one worker thread does not mark another thread's send as dropped."""
    dropping = FlakyService(matched_at=10**9)
    fine = FlakyService(matched_at=1)
    results = {}
    started = threading.Barrier(2)

    def drop():
        started.wait()
        results["drop"] = send_once(dropping, "a", "h")

    def ok():
        started.wait()
        results["ok"] = all(send_once(fine, "b", "h") for _ in range(50))

    threads = [threading.Thread(target=drop), threading.Thread(target=ok)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert results == {"drop": False, "ok": True}
    assert len(fine.delivered) == 50


def test_send_errors_pass_through(shown):
    class Broken:
        def send_response(self, response, header):
            raise RuntimeError("context invalid")

    with pytest.raises(RuntimeError, match="context invalid"):
        send_answer(Broken(), "a", "h")
    assert not getattr(answer_sender._sending, "active", False)

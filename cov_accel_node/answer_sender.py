"""Sending a service answer so that DDS discovery cannot drop it without a word.

rmw_fastrtps sends an answer only to a client whose response reader the service's
writer has matched. It waits 100 ms for that match and otherwise drops the answer and
returns RMW_RET_TIMEOUT, which rclpy turns into nothing but a RuntimeWarning ("failed to
send response (timeout): client will not receive response"): the client then waits for
ever. On a loaded host a client that calls right after ``wait_for_service()`` can be
discovered later than that (a CI run saw a first call go unanswered for 60 s).

``send_answer`` sees that warning in the thread that sends and sends the answer again
until the writer has matched the client's reader, or until a deadline. A client that has
gone is not waited for: rmw_fastrtps then reports success without sending.
"""

from __future__ import annotations

import re
import threading
import time
import warnings

SEND_TIMEOUT_WARNING = "failed to send response (timeout)"
RESEND_FOR_S = 10.0  # how long an answer is offered to a client not yet discovered
RESEND_PAUSE_S = 0.05  # between attempts (each attempt itself waits 100 ms in rmw)

_sending = threading.local()  # per thread: a send is under way / it timed out
_hook_lock = threading.Lock()


def _watching_showwarning(previous):
    def showwarning(message, category, filename, lineno, file=None, line=None):
        if (getattr(_sending, "active", False) and issubclass(category, RuntimeWarning)
                and str(message).startswith(SEND_TIMEOUT_WARNING)):
            _sending.timed_out = True
            return
        previous(message, category, filename, lineno, file, line)

    showwarning.watches_send_timeouts = True
    return showwarning


def _ensure_hook() -> None:
    """Route rclpy's send-timeout warning to this module, every occurrence of it (the
    default filter shows a warning once per source line). Checked at every send, not
    once, because a test framework's ``catch_warnings`` may have put the hook back."""
    with _hook_lock:
        if not getattr(warnings.showwarning, "watches_send_timeouts", False):
            warnings.showwarning = _watching_showwarning(warnings.showwarning)
        pattern = re.escape(SEND_TIMEOUT_WARNING)
        first = warnings.filters[0] if warnings.filters else None
        if not (first and first[0] == "always" and first[1] is not None
                and first[1].pattern == pattern):
            warnings.filterwarnings("always", message=pattern, category=RuntimeWarning)


def send_once(service, response, header) -> bool:
    """``service.send_response``; False when rmw dropped it (the reader not matched yet).
    Exceptions of the send (the node going down) pass through."""
    _ensure_hook()
    _sending.active, _sending.timed_out = True, False
    try:
        service.send_response(response, header)
    finally:
        _sending.active = False
    return not _sending.timed_out


def send_answer(service, response, header, resend_for_s: float = RESEND_FOR_S) -> int:
    """Send ``response``, again while rmw drops it, for up to ``resend_for_s``. Returns the
    number of attempts made; raises ``TimeoutError`` when the last one was dropped too."""
    deadline = time.monotonic() + resend_for_s
    attempts = 0
    while True:
        attempts += 1
        if send_once(service, response, header):
            return attempts
        if time.monotonic() >= deadline:
            raise TimeoutError(
                f"the client's response reader was not discovered within {resend_for_s:g} s "
                f"({attempts} attempts): rmw dropped the answer")
        time.sleep(RESEND_PAUSE_S)

"""The node's descendant processes (from /proc), and how to end them.

Used when the node must stop while the backend is still starting (a Verilator
model build, simulators being launched): the build runs in child processes the
node does not otherwise control, and they must not outlive it.
"""

from __future__ import annotations

import os
import signal
import time


def _parents() -> dict[int, list[int]]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if fields[0] == "Z":
            continue
        children.setdefault(int(fields[1]), []).append(int(entry))
    return children


def descendants(pid: int | None = None) -> list[int]:
    """Live descendants of ``pid`` (default: this process), parents before children."""
    children = _parents()
    found: list[int] = []
    todo = [os.getpid() if pid is None else pid]
    while todo:
        for child in children.get(todo.pop(0), []):
            if child not in found:
                found.append(child)
                todo.append(child)
    return found


def end_descendants(pid: int | None = None, grace_s: float = 2.0) -> list[int]:
    """SIGTERM every descendant, then SIGKILL what is left after ``grace_s``;
    repeats while new ones appear (a make spawning compilers). Returns the pids."""
    ended: list[int] = []
    deadline = time.monotonic() + grace_s
    sig = signal.SIGTERM
    for _ in range(50):
        pids = descendants(pid)
        if not pids:
            break
        for child in pids:
            try:
                os.kill(child, sig)
            except ProcessLookupError:
                continue
            if child not in ended:
                ended.append(child)
        time.sleep(0.1)
        if time.monotonic() > deadline:
            sig = signal.SIGKILL
    return ended

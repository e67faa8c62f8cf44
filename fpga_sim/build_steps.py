"""The steps of a Verilator model build: its commands, run so that a cancel request ends
them (and everything they started) at once, and its progress, condensed from the log.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TextIO


class BuildCancelled(RuntimeError):
    """The build was cancelled before it finished; nothing of it is kept."""


def run_cancellable(cmd: Sequence[str], cwd: os.PathLike, env: Mapping[str, str],
                    stdout: TextIO | None, cancel: threading.Event | None,
                    grace_s: float = 2.0) -> int:
    """Run one command in its own process group; return its exit code. When ``cancel``
    is set, the whole group (make and the compilers it started) is sent SIGTERM, then
    SIGKILL after ``grace_s``, and BuildCancelled is raised."""
    if cancel is not None and cancel.is_set():
        raise BuildCancelled("the build was cancelled")
    stderr = None if stdout is None else subprocess.STDOUT
    proc = subprocess.Popen(list(cmd), cwd=cwd, env=dict(env), stdout=stdout, stderr=stderr,
                            start_new_session=True)
    while True:
        try:
            return proc.wait(timeout=0.2)
        except subprocess.TimeoutExpired:
            if cancel is None or not cancel.is_set():
                continue
        _end_group(proc, grace_s)
        raise BuildCancelled("the build was cancelled")


def _end_group(proc: subprocess.Popen, grace_s: float) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(timeout=grace_s)
            if sig == signal.SIGKILL:
                return
        except subprocess.TimeoutExpired:
            continue
    # the leader is gone; make sure nothing of its group is left
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)


def follow_build_log(log_file: Path, thread: threading.Thread,
                     log: Callable[[str], None]) -> None:
    """Print condensed progress from the build log while the build runs."""
    start = time.monotonic()
    last_beat = start
    phase = "verilator"
    with open(log_file, errors="replace") as f:
        while True:
            line = f.readline()
            if not line:
                if not thread.is_alive():
                    rest = f.read()
                    if not rest:
                        break
                    line = rest
                else:
                    time.sleep(0.2)
                    now = time.monotonic()
                    if now - last_beat >= 10:
                        log(f"[build] ... {phase} still running ({now - start:.0f} s)")
                        last_beat = now
                    continue
            for text in line.splitlines():
                summary = summarise(text)
                if summary is None:
                    continue
                if summary.startswith("c++"):
                    phase = "c++ compiler"
                log(f"[build] {summary} ({time.monotonic() - start:.0f} s)")
                last_beat = time.monotonic()


def summarise(line: str) -> str | None:
    text = line.strip()
    if text.startswith(("%Error", "%Warning")):
        return text[:200]
    if text.startswith("- V e r i l a t i o n"):
        return "verilator done, compiling C++"
    if text.startswith("- Verilator: Built"):
        return "verilator: " + text[2:120]
    if text.startswith(("g++", "c++", "ccache")):
        if " -o " in text and ".o " not in text.split(" -o ", 1)[1][:200] and "-c" not in text:
            return "c++ linking"
        parts = [p for p in text.split() if p.endswith((".cpp", ".cc"))]
        if parts:
            names = [Path(p).name for p in parts]
            return "c++ " + ", ".join(names[:3]) + (" ..." if len(names) > 3 else "")
        return None
    if "error" in text.lower() and ("make" in text or "ld" in text):
        return text[:200]
    return None

"""Condensed progress of a Verilator model build, read from its log while it runs."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path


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

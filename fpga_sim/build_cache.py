"""The folder of cached Verilator builds: where it is, and keeping it small."""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import time
from pathlib import Path

STAMP = "BUILD_OK.json"  # written last: a folder without it is not a finished build


def cache_root() -> Path:
    env = os.environ.get("COV_ACCEL_SIM_CACHE")
    if env:
        return Path(env).expanduser().resolve()
    return Path.home() / ".cache" / "cov_accel" / "sim"


def slim(directory: Path, toplevel: str) -> None:
    """Drop the intermediate files (objects, precompiled headers: ~150 MB for the
    default engine); the executable only needs cocotb's libraries (rpath)."""
    keep = {toplevel, STAMP, "build.log", "public_ports.vlt"}
    for path in directory.iterdir():
        if path.name not in keep:
            if path.is_dir():
                shutil.rmtree(path, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    path.unlink()


def prune(root: Path, keep: int, min_age_s: float = 24 * 3600) -> None:
    """Remove the least recently used builds beyond ``keep`` that were not used for
    ``min_age_s`` (a running Coprocessor may restart from a recent one)."""
    builds = []
    for stamp in root.glob(f"*/{STAMP}"):
        with contextlib.suppress(OSError):
            builds.append((stamp.stat().st_mtime, stamp.parent))
    builds.sort(reverse=True)
    now = time.time()
    for mtime, folder in builds[keep:]:
        if now - mtime < min_age_s:
            continue
        lock_path = folder.with_name(folder.name + ".lock")
        with open(lock_path, "w") as lock:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                continue
            shutil.rmtree(folder, ignore_errors=True)
        with contextlib.suppress(OSError):
            lock_path.unlink()


def clear_cache(cache: Path | None = None, pattern: str = "*") -> int:
    """Remove cached builds whose folder matches ``pattern``; return how many."""
    root = cache or cache_root()
    removed = 0
    for path in root.glob(pattern):
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
            removed += 1
        else:
            with contextlib.suppress(OSError):
                path.unlink()
    return removed

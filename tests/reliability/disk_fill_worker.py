"""Run by ``test_rel_disk_fill.py`` inside a user + mount namespace, on a small tmpfs
mounted at ``DIR`` (a real file system that fills): a ``TimingLog`` writes records,
the disk is filled with a filler file, more records are written (held in memory, then
dropped once ``hold_bytes`` wait), the filler is removed, more records are written, the
log is closed. A second log is closed while the disk is still full. Copies of the files
(taken while the disk was full and at the end) go to ``OUT`` (outside the tmpfs); what
each write said goes to ``OUT/result.json``.

    python disk_fill_worker.py DIR OUT HOLD_BYTES
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import sys
from pathlib import Path

from cov_accel_msgs.msg import AccelTiming

from cov_accel_node.timing_log import TimingLog, TimingLogError


def timing(i: int) -> AccelTiming:
    t = AccelTiming()
    t.header.stamp.sec, t.header.stamp.nanosec = 1_700_000_000 + i, 0
    t.request_id, t.backend, t.success = i, "golden", True
    return t


def fill(directory: Path) -> int:
    """Write a filler file until the file system is full; returns its size."""
    size = 0
    with open(directory / "filler", "wb", buffering=0) as f:
        block = b"\0" * 4096
        while True:
            try:
                written = f.write(block)
            except OSError as exc:
                if exc.errno != errno.ENOSPC:
                    raise
                break
            size += written
        # the last few bytes too: nothing may fit any more
        for _ in range(4096):
            try:
                if not f.write(b"\0"):
                    break
                size += 1
            except OSError:
                break
    return size


def main() -> int:
    directory, out, hold_bytes = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
    result: dict = {"writes": {}, "notes": []}

    def write(log, i: int) -> None:
        try:
            log.write(timing(i))
            result["writes"][i] = "written"
        except TimingLogError as exc:
            result["writes"][i] = "dropped" if "dropped" in str(exc) else "held"
            result.setdefault("messages", {})[i] = str(exc)

    # 1. fills and frees again. (The log's last page on the tmpfs may still take a few
    # records after the filler: write until records are held, then dropped.)
    path = directory / "fills.mcap"
    log = TimingLog(path, hold_bytes=hold_bytes, notify=result["notes"].append)
    for i in range(1, 6):
        write(log, i)
    result["filler_bytes"] = fill(directory)
    i = 6
    while list(result["writes"].values()).count("dropped") < 3 and i < 200:
        write(log, i)
        if result["writes"][i] == "held" and not (out / "during.mcap").exists():
            shutil.copyfile(path, out / "during.mcap")  # the file while writes fail
        i += 1
    result["during"] = {"records": log.records, "held": log.held, "dropped": log.dropped,
                        "size": os.path.getsize(path)}
    os.remove(directory / "filler")
    result["freed_at"] = freed = i
    for k in range(freed, freed + 5):
        write(log, k)
    log.close()
    result["end"] = {"records": log.records, "held": log.held, "dropped": log.dropped}
    shutil.copyfile(path, out / "fills.mcap")

    # 2. still full at the stop: the held records are lost, the file is unfinished
    path = directory / "stays_full.mcap"
    log = TimingLog(path, hold_bytes=hold_bytes, notify=result["notes"].append)
    for i in range(101, 104):
        write(log, i)
    fill(directory)
    i = 104
    while "held" not in [result["writes"][k] for k in result["writes"] if k >= 104] \
            and i < 200:
        write(log, i)
        i += 1
    write(log, i)  # one more held
    try:
        log.close()
        result["close_error"] = None
    except OSError as exc:
        result["close_error"] = str(exc)
    result["stays_full"] = {"records": log.records}
    shutil.copyfile(path, out / "stays_full.mcap")
    (out / "result.json").write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A disk that fills and frees again, on a real file system: a small tmpfs mounted in a
user + mount namespace (``unshare --user --map-root-user --mount``; no root needed, and
the machine's mounts are untouched: the mount exists only for the processes inside).
Skipped, with the reason, where the kernel forbids such namespaces.

* the timing log itself (``disk_fill_worker.py`` in the namespace): the records written
  before the disk filled are readable while writes fail (the file ends after a complete
  record: no partial chunk), records are held in memory and then dropped once
  ``hold_bytes`` wait, the held ones reach the file when space returns, the finished
  file is consistent (seeking reader, summary statistics, ``mcap doctor`` rules) and
  ``--recover`` keeps every record; a log still full at its stop loses only what was
  held and ``--recover`` finishes it;
* the reader: a partial chunk in the middle of a file (what a writer without the
  cut-back leaves) does not hide the records after it (``iter_records``, ``--recover``),
  where mcap's own streaming reader stops at it;
* the node (golden) with its timing log on the tmpfs: every request answered while the
  disk is full, the log says so and says when writing works again, and the records of
  before and after are in the file.

(The file-size-limit variant, EFBIG instead of ENOSPC, is ``test_rel_log_faults.py``.)
"""

from __future__ import annotations

import functools
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cov_accel_msgs.msg import AccelTiming
from disk_fill_worker import timing
from mcap_check import doctor_problems
from node_harness import bits_equal, connect, descendants
from rel_helpers import LoggingNode, report

from cov_accel_node.timing_log import TimingLog, iter_records, read_timings, recover
from fpga_sim import block_augment
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 87
HERE = Path(__file__).resolve().parent
TMPFS_BYTES = 128 * 1024


@functools.lru_cache(maxsize=1)
def _namespace_problem() -> str | None:
    """None when a tmpfs can be mounted in a user + mount namespace here, else why not."""
    if shutil.which("unshare") is None:
        return "no `unshare` (util-linux) on this machine"
    probe = Path(os.environ.get("TMPDIR", "/tmp")) / f"cov_accel_ns_probe_{os.getpid()}"
    probe.mkdir(exist_ok=True)
    try:
        done = subprocess.run(
            ["unshare", "--user", "--map-root-user", "--mount", "sh", "-c",
             f"mount -t tmpfs -o size=64k tmpfs {probe} && touch {probe}/x"],
            capture_output=True, text=True, timeout=30)
    finally:
        shutil.rmtree(probe, ignore_errors=True)
    if done.returncode != 0:
        return ("the kernel forbids mounting a tmpfs in an unprivileged user + mount "
                f"namespace here ({done.stderr.strip() or done.returncode})")
    return None


@pytest.fixture
def tmpfs_allowed():
    problem = _namespace_problem()
    if problem:
        pytest.skip(problem)


def _in_tmpfs(mount: Path, command: list[str], size: int = TMPFS_BYTES) -> list[str]:
    """``command`` run in a new user + mount namespace with a tmpfs of ``size`` bytes
    at ``mount``."""
    script = f'mount -t tmpfs -o size={size} tmpfs "$0" && exec "$@"'
    return ["unshare", "--user", "--map-root-user", "--mount", "sh", "-c", script,
            str(mount), *command]


def _record_bytes(tmp_path: Path) -> int:
    """What one record adds to a log (its chunk and message index)."""
    path = tmp_path / "size_probe.mcap"
    with TimingLog(path) as log:
        log.write(timing(1))
        one = path.stat().st_size
        log.write(timing(2))
        return path.stat().st_size - one


def _seeking_read(path: Path) -> tuple[list[int], int]:
    """Request ids through mcap's seeking reader (summary and chunk indexes) and the
    message count of the summary's statistics."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    with open(path, "rb") as f:
        reader = make_reader(f)
        count = reader.get_summary().statistics.message_count
        ids = [deserialize_message(m.data, AccelTiming).request_id
               for _, _, m in reader.iter_messages(log_time_order=False)]
    return ids, count


def test_timing_log_on_a_disk_that_fills_and_frees(tmpfs_allowed, tmp_path):
    per_record = _record_bytes(tmp_path)
    hold = 8 * per_record
    mount, out = tmp_path / "fs", tmp_path / "out"
    mount.mkdir()
    out.mkdir()
    done = subprocess.run(
        _in_tmpfs(mount, [sys.executable, str(HERE / "disk_fill_worker.py"), str(mount),
                          str(out), str(hold)]),
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert not list(mount.iterdir()), "the tmpfs was visible outside its namespace"
    result = json.loads((out / "result.json").read_text())
    writes = {int(k): v for k, v in result["writes"].items()}
    first = [i for i in sorted(writes) if i < 100]
    held = [i for i in first if writes[i] == "held"]
    dropped = [i for i in first if writes[i] == "dropped"]
    freed = result["freed_at"]
    before = [i for i in first if i < freed and writes[i] == "written"]
    after = [i for i in first if i >= freed]
    # the disk really filled: records were held, then dropped, in that order
    assert held and len(dropped) == 3, writes
    assert before == list(range(1, held[0])) and max(held) < min(dropped), writes
    assert all(writes[i] == "written" for i in after), writes
    assert all("No space left on device" in m for m in result["messages"].values())

    # while writes failed: the file ends after its last complete record
    gaps: list = []
    during = [t.request_id for t in read_timings(out / "during.mcap")]
    list(iter_records(out / "during.mcap", gaps))
    assert during == before and gaps == [], (during, gaps)
    assert result["during"]["records"] == len(before)

    # space returned: the held records and the later ones are in the file, in order,
    # the dropped ones are not; the finished file is consistent
    kept = before + held + after
    assert [t.request_id for t in read_timings(out / "fills.mcap")] == kept
    ids, count = _seeking_read(out / "fills.mcap")
    assert ids == kept and count == len(kept)
    assert doctor_problems(out / "fills.mcap") == []
    assert result["end"] == {"records": len(kept), "held": 0, "dropped": 3}
    notes = result["notes"]
    assert "cannot be written ([Errno 28] No space left on device)" in notes[0], notes
    assert f"is written again: {len(held)} records held in memory" in notes[1], notes
    gaps = []
    assert recover(out / "fills.mcap", tmp_path / "fills_recovered.mcap", gaps) == len(kept)
    assert gaps == []

    # still full at the stop: the records in the file are kept, the held ones are lost
    second = [i for i in sorted(writes) if i > 100]
    in_file = [i for i in second if writes[i] == "written"]
    lost = [i for i in second if writes[i] == "held"]
    assert lost and f"{len(lost)} records held in memory are lost" in result["close_error"]
    assert [t.request_id for t in read_timings(out / "stays_full.mcap")] == in_file
    fixed = tmp_path / "stays_full_recovered.mcap"
    assert recover(out / "stays_full.mcap", fixed) == len(in_file)
    assert _seeking_read(fixed) == (in_file, len(in_file))
    report(f"disk fill (tmpfs {TMPFS_BYTES // 1024} KiB in a user + mount namespace, records "
           f"of {per_record} B, hold {hold} B): {len(before)} records written, then ENOSPC: "
           f"{len(held)} held in memory, {len(dropped)} dropped; space freed: the {len(held)} "
           f"held and {len(after)} new written; finished file {len(kept)} records, "
           f"consistent; full at the stop: {len(in_file)} kept, {len(lost)} held lost, "
           f"--recover kept {len(in_file)}")


def test_partial_chunk_does_not_hide_later_records(tmp_path):
    """A partial chunk between two records (what a writer without the cut-back leaves
    when a write fails part-way and a later one succeeds): every complete record before
    and after it is read, and ``--recover`` keeps them all."""
    from mcap.stream_reader import StreamReader

    path = tmp_path / "whole.mcap"
    offsets = []
    with TimingLog(path) as log:
        for i in range(1, 11):
            offsets.append(path.stat().st_size)
            log.write(timing(i))
        offsets.append(path.stat().st_size)
    data = path.read_bytes()
    damaged = tmp_path / "damaged.mcap"
    for cut in (3, 40, 150):  # part of record 6's chunk: its opcode, its header, its data
        partial = data[offsets[5]:offsets[5] + cut]
        damaged.unlink(missing_ok=True)
        damaged.write_bytes(data[:offsets[6]] + partial + data[offsets[6]:])
        gaps: list = []
        ids = [t.request_id for t in read_timings(damaged)]
        list(iter_records(damaged, gaps))
        assert ids == list(range(1, 11)), (cut, ids)
        assert gaps == [(offsets[6], offsets[6] + cut)], (cut, gaps)
        # mcap's streaming reader stops at the damage (so the search forward is needed)
        seen = 0
        with open(damaged, "rb") as f:
            try:
                for record in StreamReader(f, validate_crcs=True).records:
                    seen += type(record).__name__ == "Message"
            except Exception:  # noqa: BLE001 - the damage
                pass
        assert seen < 10, cut
        fixed = tmp_path / f"fixed{cut}.mcap"
        assert recover(damaged, fixed) == 10
        assert _seeking_read(fixed) == (list(range(1, 11)), 10)
    out = subprocess.run([sys.executable, "-m", "cov_accel_node.timing_log", str(damaged),
                          "--recover", str(tmp_path / "cli.mcap")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "recovered 10 records" in out.stdout
    assert f"skipped 150 bytes at offset {offsets[6]}" in out.stdout, out.stdout
    report("disk fill: a partial chunk (3, 40 or 150 bytes of a record) between records 6 "
           "and 7 of 10: all 10 read and kept by --recover (mcap's streaming reader stops "
           "at it)")


class TmpfsNode(LoggingNode):
    """A golden node in a user + mount namespace whose timing log is on a small tmpfs
    (rel_helpers.LoggingNode); the test reaches the tmpfs through ``/proc/<node>/root``."""

    def __init__(self, workdir: Path, namespace: str):
        self.mount = workdir / "fs"
        self.mount.mkdir()
        self.log_name = "timing.mcap"
        # sh (in the namespace) waits for the node and then copies the log out, since
        # the tmpfs goes with the namespace
        script = (f'mount -t tmpfs -o size={TMPFS_BYTES} tmpfs "{self.mount}" && '
                  f'{{ "$@"; status=$?; cp "{self.mount}/{self.log_name}" "{workdir}/"; '
                  f'exit $status; }}')
        super().__init__(self.mount / self.log_name, namespace, DOMAIN_ID,
                         launcher=lambda args: ["unshare", "--user", "--map-root-user",
                                                "--mount", "sh", "-c", script, "sh", *args])
        self.copied = workdir / self.log_name
        self.node_pid = None

    def find_node(self, timeout_s: float = 30) -> int:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for pid in descendants(self.proc.pid):
                try:
                    cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
                except OSError:
                    continue
                args = cmdline.split(b"\0")
                # (not the shell's child before it has exec'd the node)
                if args[0] != b"sh" and any(a.endswith(b"cov_accel_node") for a in args):
                    self.node_pid = pid
                    return pid
            time.sleep(0.1)
        raise AssertionError("the node did not start:\n" + self.output())

    @property
    def fs(self) -> Path:
        """The tmpfs as the node sees it."""
        return Path(f"/proc/{self.node_pid}/root") / str(self.mount).lstrip("/")

    def stop(self) -> int:
        """SIGINT to the node (not to the shell, which copies the log out after it)."""
        return self._stop(self.node_pid)


def test_node_on_a_disk_that_fills_and_frees(tmpfs_allowed, ros_context, tmp_path):
    node = TmpfsNode(tmp_path, "diskfill")
    try:
        client = connect(node, ros_context, "diskfill_client", timeout_s=120)
        node.find_node()
        rng = np.random.default_rng(17)
        answered: list[int] = []

        def requests(count: int) -> None:
            for _ in range(count):
                job = random_scenario(rng, 2, 3)
                response, matrix, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd)
                assert response.success, response.message
                assert bits_equal(matrix, block_augment(job.P, job.dydxv, job.dydhd,
                                                        job.padd))
                answered.append(response.timing.request_id)

        try:
            requests(5)
            before = list(answered)
            from disk_fill_worker import fill

            fill(node.fs)
            requests(25)  # the log's last page takes a few, then writes fail
            during = answered[len(before):]
            deadline = time.monotonic() + 10
            while "waits in memory" not in node.output() and time.monotonic() < deadline:
                time.sleep(0.1)
            (node.fs / "filler").unlink()
            requests(5)
            after = answered[len(before) + len(during):]
        finally:
            client.close()
    finally:
        status = node.stop()
    out = node.output()
    assert status == 0, out
    assert "Traceback" not in out, out
    waiting = [line for line in out.splitlines() if "could not record timing of request" in line]
    assert waiting and all("No space left on device" in line and "waits in memory" in line
                           for line in waiting), out
    assert "cannot be written ([Errno 28] No space left on device) after" in out, out
    assert "is written again:" in out, out
    assert f"timing log closed: {node.mount / node.log_name} ({len(answered)} records)" in out
    kept = [t.request_id for t in read_timings(node.copied)]
    assert kept == answered, (kept, answered)
    assert _seeking_read(node.copied) == (answered, len(answered))
    report(f"disk fill, node on a {TMPFS_BYTES // 1024} KiB tmpfs: {len(answered)}/"
           f"{len(answered)} requests answered bit-exact; {len(waiting)} records waited in "
           f"memory while the disk was full ({len(before)} before, {len(during)} during, "
           f"{len(after)} after the filler went); the finished log holds all "
           f"{len(kept)}")

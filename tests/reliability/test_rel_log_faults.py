"""The timing log's disk full or its path unwritable: the node keeps serving, says so
in its log, and loses nothing it had already logged.

"Disk full" without touching the machine: the node runs with a file-size limit
(RLIMIT_FSIZE; Python ignores SIGXFSZ, so a write past the limit fails with EFBIG,
as a full disk fails with ENOSPC) and its output goes to a pipe (not limited).
"Unwritable": a path under a regular file, a path in /proc, an existing file (we run
as root, so a chmod 0500 directory would not stop us: checked in
``test_root_ignores_directory_permissions``).
"""

from __future__ import annotations

import os
import resource
import time

import numpy as np
import pytest
from disk_fill_worker import timing
from node_harness import bits_equal, connect
from rel_helpers import LoggingNode, report

from cov_accel_node.timing_log import TimingLog, read_timings, recover
from fpga_sim import block_augment
from fpga_sim.scenarios import random_scenario

DOMAIN_ID = 86


class LimitedNode(LoggingNode):
    """A golden node with a timing log (rel_helpers.LoggingNode) and an optional
    file-size limit."""

    def __init__(self, timing_log, fsize: int | None = None, domain_id: int = DOMAIN_ID,
                 namespace: str = "logfault"):
        def limit():
            if fsize is not None:
                resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

        super().__init__(timing_log, namespace, domain_id, preexec_fn=limit)


@pytest.fixture
def limited(ros_context):
    nodes = []

    def factory(*args, **kwargs):
        node = LimitedNode(*args, **kwargs)
        nodes.append(node)
        return node

    yield factory
    for node in nodes:
        node.stop()


def _requests(node, ros_context, count: int, seed: int = 0) -> list:
    client = connect(node, ros_context, f"logfault_client_{seed}", timeout_s=60)
    responses = []
    try:
        rng = np.random.default_rng(seed)
        for _ in range(count):
            job = random_scenario(rng, 2, 3)
            response, matrix, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd)
            assert response.success, response.message
            assert bits_equal(matrix, block_augment(job.P, job.dydxv, job.dydhd, job.padd))
            responses.append(response)
    finally:
        client.close()
    return responses


def test_root_ignores_directory_permissions(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir(mode=0o500)
    try:
        (folder / "probe").write_bytes(b"x")
        writable = True
    except PermissionError:
        writable = False
    if os.geteuid() == 0:
        assert writable, "root could not write into a 0500 directory?"
    else:
        assert not writable


@pytest.mark.parametrize("where", ["under_a_file", "in_proc", "existing_file"])
def test_unwritable_log_path_at_start_up(limited, ros_context, tmp_path, where):
    if where == "under_a_file":
        (tmp_path / "afile").write_text("not a folder")
        path = tmp_path / "afile" / "timing.mcap"
    elif where == "in_proc":
        path = "/proc/cov_accel_reliability/timing.mcap"
    else:
        path = tmp_path / "old.mcap"
        path.write_bytes(b"an earlier log, never overwritten")
    node = limited(path, namespace=f"unwritable_{where}")
    _requests(node, ros_context, 3)
    assert node.stop() == 0, node.output()
    out = node.output()
    assert f"the timing log {path} cannot be written" in out, out
    assert "serving without it" in out and "Traceback" not in out, out
    if where == "existing_file":
        assert path.read_bytes() == b"an earlier log, never overwritten"
    report(f"log fault: timing log {where.replace('_', ' ')} at start-up: node served 3 "
           f"requests without the file and said so")


def test_disk_full_at_start_up(limited, ros_context, tmp_path):
    path = tmp_path / "full.mcap"
    node = limited(path, fsize=16, namespace="full_start")  # less than the MCAP header
    _requests(node, ros_context, 3)
    assert node.stop() == 0, node.output()
    out = node.output()
    assert "cannot be written ([Errno 27] File too large)" in out, out
    assert "serving without it" in out and "Traceback" not in out, out
    report("log fault: disk full at start-up: node served 3 requests without the file and "
           "said so")


def _limit_for(tmp_path, records: int) -> int:
    """A file-size limit that lets a timing log take about ``records`` records: the size
    of a log after that many (measured: the first record also writes the channel and
    schema, about 3 kB), plus half a record."""
    path = tmp_path / "size_probe.mcap"
    with TimingLog(path) as log:
        for i in range(1, records + 2):
            log.write(timing(i))
            if i == records:
                size = path.stat().st_size
        return size + (path.stat().st_size - size) // 2


def test_disk_full_while_serving(limited, ros_context, tmp_path):
    """The disk fills after a few records: every request is still answered, each
    record that cannot be written is named in the node's log, the records written
    before are all readable, and the stop is clean."""
    path = tmp_path / "filling.mcap"
    node = limited(path, fsize=_limit_for(tmp_path, 5), namespace="full_run")
    responses = _requests(node, ros_context, 15)
    time.sleep(0.2)
    status = node.stop()
    out = node.output()
    failed = [line for line in out.splitlines() if "could not record timing of request" in line]
    assert failed and all("File too large" in line for line in failed), out
    assert status == 0, out
    assert "could not be finished" in out and "--recover" in out, out
    assert "Traceback" not in out, out
    kept = read_timings(path)
    ids = [r.timing.request_id for r in responses]
    assert kept, "no record was written before the limit: the test would show nothing"
    assert [t.request_id for t in kept] == ids[: len(kept)]
    assert len(kept) + len(failed) == len(responses)
    assert recover(path, tmp_path / "recovered.mcap") == len(kept)
    report(f"log fault: disk full while serving: 15/15 requests answered, {len(kept)} records "
           f"kept and readable, {len(failed)} named as not recorded in the node's log")

"""A colcon install runs the rtl backend: the README's colcon command, as written, in a
fresh workspace holding a copy of this repository; then the installed ``cov_accel_node``
(from ``install/setup.bash``, not from the checkout) serves one request on a small
LANES = 1 engine whose RTL it finds in the installed share directory, and the installed
``cov_accel_bench`` module starts from the install prefix."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOMAIN_ID = 39

pytestmark = pytest.mark.skipif(shutil.which("colcon") is None,
                                reason="colcon is not installed (requirements.txt has it)")


def _readme_colcon_command() -> str:
    text = (ROOT / "README.md").read_text()
    match = re.search(r"^    (colcon build .*?)\n\n", text, flags=re.M | re.S)
    assert match, "the README has no colcon build command"
    return match.group(1).replace("\\\n", " ")


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    ws = tmp_path_factory.mktemp("colcon_ws")
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        target = ws / "src" / "cov_accel" / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target)
    proc = subprocess.run(["bash", "-c", _readme_colcon_command()], cwd=ws,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return ws


def _env(tmp_path: Path) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               COV_ACCEL_SIM_CACHE=str(tmp_path / "sim_cache"), PYTHONUNBUFFERED="1")
    env.pop("PYTHONPATH", None)
    return env


def _in_install(ws: Path, command: str) -> list[str]:
    """``command`` in bash after sourcing the install (exec: signals reach it)."""
    return ["bash", "-c", f"source {ws}/install/setup.bash && exec {command}"]


CLIENT = r"""
import sys, rclpy, numpy as np
import fpga_sim, cov_accel_node
from cov_accel_node.client import CovAccelClient
from fpga_sim import block_augment
from fpga_sim.scenarios import random_scenario
assert "/install/cov_accel/" in fpga_sim.__file__, fpga_sim.__file__
rclpy.init()
client = CovAccelClient("colcon_client", timeout_s=600)
assert client.wait(600), "no service"
job = random_scenario(np.random.default_rng(5), 1, 2)
response, matrix, _ = client.compute(job.P, job.dydxv, job.dydhd, job.padd, timeout_s=600)
assert response.success, response.message
assert response.timing.backend == "rtl" and response.timing.lanes == 1
golden = block_augment(job.P, job.dydxv, job.dydhd, job.padd)
assert np.array_equal(matrix.view(np.uint64), golden.view(np.uint64))
print("ANSWERED", response.timing.total_cycles)
client.close()
rclpy.shutdown()
"""


def test_installed_node_serves_a_request_on_the_rtl_backend(workspace, tmp_path):
    share = workspace / "install" / "cov_accel" / "share" / "cov_accel"
    assert (share / "rtl" / "cov_engine.v").is_file() and (share / "hdl").is_dir()
    (tmp_path / "client.py").write_text(CLIENT)
    env = _env(tmp_path)
    # the console script where `ros2 run cov_accel cov_accel_node` finds it
    script = workspace / "install" / "cov_accel" / "lib" / "cov_accel" / "cov_accel_node"
    log_path = tmp_path / "node.log"
    with open(log_path, "w") as log:
        node = subprocess.Popen(_in_install(workspace, f"{script} --ros-args -p backend:=rtl "
                                            "-p lanes:=1 -p max_n:=2 -p max_state:=19 "
                                            "-p timing_log:=none"),
                                cwd=tmp_path, env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            client = subprocess.run(_in_install(workspace, f"{sys.executable} client.py"),
                                    cwd=tmp_path, env=env, capture_output=True, text=True,
                                    timeout=1200)
        finally:
            node.send_signal(signal.SIGINT)
            status = node.wait(60)
    output = log_path.read_text()
    assert client.returncode == 0, client.stdout + client.stderr + output
    assert "ANSWERED" in client.stdout
    assert status == 0, output
    assert f"from {share / 'rtl'}" in output, "the node did not build from the share dir"


def test_installed_bench_starts_from_the_prefix(workspace, tmp_path):
    bench = workspace / "install" / "cov_accel" / "lib" / "cov_accel" / "cov_accel_bench"
    probe = ("import bench.main as m; "
             "print(m.__file__, m.IN_CHECKOUT, m.SYNTH_JSON.is_file(), m.default_out(True))")
    help_run = subprocess.run(_in_install(workspace, f"{bench} --help"), cwd=tmp_path,
                              env=_env(tmp_path), capture_output=True, text=True, timeout=120)
    assert help_run.returncode == 0 and "--quick" in help_run.stdout, help_run.stderr
    proc = subprocess.run(_in_install(workspace, f"{sys.executable} -c '{probe}'"), cwd=tmp_path,
                          env=_env(tmp_path), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    where, in_checkout, synth, out = proc.stdout.split()
    assert "/install/cov_accel/" in where and (in_checkout, synth) == ("False", "True")
    assert out == str(tmp_path / "bench-quick")

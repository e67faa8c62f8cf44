"""config/cov_accel.yaml: every parameter of the node with its default, installed to
share/cov_accel/config/, and read by `cov_accel_node --ros-args --params-file`."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import yaml
from ament_index_python.packages import get_package_share_directory
from node_harness import node_command

from cov_accel_node.service_node import PARAMETERS

DOMAIN_ID = 65
ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "cov_accel.yaml"


def test_every_parameter_with_its_default_and_description():
    text = CONFIG.read_text()
    params = yaml.safe_load(text)["/**"]["ros__parameters"]
    assert params == {name: default for name, (default, _, _) in PARAMETERS.items()}
    flat = " ".join(line.strip("# ").strip() for line in text.splitlines()
                    if line.strip().startswith("#"))
    for _, (_, _, description) in PARAMETERS.items():
        assert " ".join(description.split()) in flat
    installed = Path(get_package_share_directory("cov_accel")) / "config" / "cov_accel.yaml"
    assert installed.read_text() == text
    launch = Path(get_package_share_directory("cov_accel")) / "launch" / "cov_accel.launch.py"
    assert launch.read_text() == (ROOT / "launch" / "cov_accel.launch.py").read_text()


def test_node_reads_the_params_file(tmp_path):
    params = yaml.safe_load(CONFIG.read_text())
    values = params["/**"]["ros__parameters"]
    log = tmp_path / "from_file.mcap"
    values.update(backend="golden", lanes=6, timing_log=str(log))
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    out = tmp_path / "node.log"
    with open(out, "w") as sink:
        proc = subprocess.Popen(node_command() + ["--ros-args", "--params-file", str(path)],
                                cwd=tmp_path, env=env, stdout=sink, stderr=subprocess.STDOUT,
                                start_new_session=True)
        try:
            deadline = time.monotonic() + 60
            while "serving /cov_accel/compute_covariance" not in out.read_text():
                assert proc.poll() is None and time.monotonic() < deadline, out.read_text()
                time.sleep(0.1)
            proc.send_signal(signal.SIGINT)
            assert proc.wait(30) == 0
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
    text = out.read_text()
    assert "starting the golden backend (6 lanes" in text, text
    assert f"timing log: {log}" in text and log.is_file()

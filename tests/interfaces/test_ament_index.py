"""`ros2 run cov_accel cov_accel_node` in the set-up venv: scripts/setup.sh registers the
package in the venv's ament index, and ros2cli's lookups (ament_index_python: the
package prefix, then the executables in <prefix>/lib/<package>) find it."""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from ament_index_python.resources import get_resources

ROOT = Path(__file__).resolve().parents[2]
EXECUTABLES = {"cov_accel_node", "cov_accel_demo_client", "cov_accel_slam_demo",
               "cov_accel_replay", "cov_accel_make_bags", "cov_accel_bench"}


def test_package_is_in_the_venvs_ament_index():
    assert "cov_accel" in get_resources("packages")
    prefix = Path(get_package_prefix("cov_accel"))
    assert prefix.resolve() == Path(sys.prefix).resolve()
    share = Path(get_package_share_directory("cov_accel"))
    assert share == prefix / "share" / "cov_accel"
    installed = ET.parse(share / "package.xml").getroot()
    assert installed.findtext("name") == "cov_accel"
    assert (share / "package.xml").read_text() == (ROOT / "package.xml").read_text()


def test_executables_where_ros2_run_looks():
    """ros2cli's get_executable_path: <package prefix>/lib/<package>/<name>, executable."""
    lib = Path(get_package_prefix("cov_accel")) / "lib" / "cov_accel"
    found = {p.name for p in lib.iterdir() if p.is_file() and os.access(p, os.X_OK)}
    assert EXECUTABLES <= found, found
    # the one ros2 run starts answers (without starting a node)
    out = subprocess.run([str(lib / "cov_accel_replay"), "--help"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0 and "usage" in out.stdout.lower(), out.stderr

"""ament_python package cov_accel: the ROS 2 node (cov_accel_node), the simulated
coprocessor (fpga_sim) and the benchmarks (bench), with the RTL and the simulation
harness installed into share/cov_accel/ (where fpga_sim.build finds them)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "cov_accel"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["cov_accel_node", "cov_accel_node.*",
                                    "fpga_sim", "fpga_sim.*", "bench"]),
    package_data={"bench": ["synth.json"],
                  "fpga_sim": ["hdl/*.v", "hdl/*.vh", "hdl/*.cpp", "profiles.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", ["config/cov_accel.yaml"]),
        (f"share/{PACKAGE}/launch", ["launch/cov_accel.launch.py"]),
        (f"share/{PACKAGE}/rtl", glob("rtl/*.v") + glob("rtl/*.vh")),
        (f"share/{PACKAGE}/hdl", glob("fpga_sim/hdl/*.v") + glob("fpga_sim/hdl/*.vh")
         + glob("fpga_sim/hdl/*.cpp")),
    ],
    install_requires=["setuptools", "numpy"],
    zip_safe=False,
    maintainer="cov_accel developers",
    maintainer_email="dev@cov-accel.example.com",
    description="ROS 2 covariance-augmentation service offloaded to a simulated FPGA",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "cov_accel_node = cov_accel_node.service_node:main",
            "cov_accel_demo_client = cov_accel_node.demo_client:main",
            "cov_accel_slam_demo = cov_accel_node.slam.demo:main",
            "cov_accel_replay = cov_accel_node.bags.replay:main",
            "cov_accel_make_bags = cov_accel_node.bags.make_bags:main",
            "cov_accel_bench = bench.main:main",
        ],
    },
)

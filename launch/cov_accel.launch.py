"""Start cov_accel_node with config/cov_accel.yaml; `backend`, `profile`, `lanes` and
`timing_log` can be overridden: ros2 launch cov_accel cov_accel.launch.py backend:=golden"""

from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription


def generate_launch_description():
    params_file = PathJoinSubstitution([FindPackageShare("cov_accel"), "config",
                                        "cov_accel.yaml"])
    return LaunchDescription([
        DeclareLaunchArgument("backend", default_value="rtl",
                              description="rtl, golden or conventional"),
        DeclareLaunchArgument("profile", default_value="",
                              description="hardware profile (fpga_sim/profiles.json; '' for "
                                          "the default, placed-and-routed one)"),
        DeclareLaunchArgument("lanes", default_value="0",
                              description="multiply-accumulate lanes of the coprocessor "
                                          "(0: the profile's)"),
        DeclareLaunchArgument("timing_log", default_value="",
                              description="MCAP timing log path ('' for the default name, "
                                          "'none' for no log)"),
        Node(package="cov_accel", executable="cov_accel_node", name="cov_accel",
             output="screen",
             parameters=[params_file, {
                 "backend": ParameterValue(LaunchConfiguration("backend"), value_type=str),
                 "profile": ParameterValue(LaunchConfiguration("profile"), value_type=str),
                 "lanes": ParameterValue(LaunchConfiguration("lanes"), value_type=int),
                 "timing_log": ParameterValue(LaunchConfiguration("timing_log"),
                                              value_type=str)}]),
    ])

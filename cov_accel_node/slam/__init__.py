"""The monocular EKF SLAM client of the node: camera, inverse-depth initialisation, the
filter, the simulated world and the demo command."""

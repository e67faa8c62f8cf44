"""The SLAM demo's map as ROS messages: ``visualization_msgs/MarkerArray`` on
``/cov_accel_slam/map`` and ``geometry_msgs/PoseStamped`` on ``/cov_accel_slam/camera_pose``
(RViz and Foxglove draw both). The geometry is ``slam.map_geometry`` (no ROS).

One MarkerArray per frame, in frame ``world`` (Civera's world frame: z forward, y down):

* ``DELETEALL`` first, so features deleted from the filter disappear;
* namespace ``features``, id = the feature's world point id: a ``SPHERE`` scaled to the
  3-sigma ellipsoid (a sphere marker's scale is its diameter along each axis: 2 x the
  semi-axes), oriented along the eigenvectors, coloured by age (new yellow, old blue);
* namespace ``trajectory``, id 0: the estimated camera positions so far, a ``LINE_STRIP``;
* namespace ``camera``, id 0: the current camera, an ``ARROW`` along its optical axis.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cov_accel_node.slam.map_geometry import (
    MapFeatureView,
    age_colour,
    camera_arrow_orientation,
)

MAP_TOPIC = "/cov_accel_slam/map"
POSE_TOPIC = "/cov_accel_slam/camera_pose"
MAP_TYPE = "visualization_msgs/msg/MarkerArray"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
FRAME_ID = "world"
FEATURES_NS, TRAJECTORY_NS, CAMERA_NS = "features", "trajectory", "camera"


def _stamp(ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _pose(position, q_wxyz):
    from geometry_msgs.msg import Point, Pose, Quaternion

    w, x, y, z = (float(v) for v in q_wxyz)
    px, py, pz = (float(v) for v in position)
    return Pose(position=Point(x=px, y=py, z=pz), orientation=Quaternion(x=x, y=y, z=z, w=w))


def map_markers(views: Sequence[MapFeatureView], trajectory: np.ndarray, camera_position,
                camera_q_wxyz, stamp_ns: int, frame_id: str = FRAME_ID):
    """The MarkerArray of one frame (``trajectory``: (k, 3) camera positions so far)."""
    from geometry_msgs.msg import Point, Vector3
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    stamp = _stamp(stamp_ns)

    def marker(ns: str, mid: int, kind: int) -> Marker:
        m = Marker(ns=ns, id=int(mid), type=kind, action=Marker.ADD)
        m.header.frame_id = frame_id
        m.header.stamp = stamp
        m.frame_locked = False
        return m

    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    clear.header.stamp = stamp
    out = [clear]
    for view in views:
        e = view.ellipsoid
        m = marker(FEATURES_NS, view.point_id, Marker.SPHERE)
        m.pose = _pose(e.center, e.orientation)
        dx, dy, dz = (float(2.0 * a) for a in e.semi_axes)
        m.scale = Vector3(x=dx, y=dy, z=dz)
        r, g, b = age_colour(view.age)
        m.color = ColorRGBA(r=r, g=g, b=b, a=0.5)
        out.append(m)
    line = marker(TRAJECTORY_NS, 0, Marker.LINE_STRIP)
    line.pose.orientation.w = 1.0
    line.scale.x = 0.02  # line width (m)
    line.color = ColorRGBA(r=0.1, g=0.8, b=0.2, a=1.0)
    line.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                   for p in np.asarray(trajectory).reshape(-1, 3)]
    out.append(line)
    arrow = marker(CAMERA_NS, 0, Marker.ARROW)
    arrow.pose = _pose(camera_position, camera_arrow_orientation(camera_q_wxyz))
    arrow.scale = Vector3(x=0.5, y=0.06, z=0.06)  # length, shaft and head diameter (m)
    arrow.color = ColorRGBA(r=1.0, g=0.2, b=0.2, a=1.0)
    out.append(arrow)
    return MarkerArray(markers=out)


def camera_pose(position, q_wxyz, stamp_ns: int, frame_id: str = FRAME_ID):
    """The estimated camera pose (orientation q_wc: camera frame to world)."""
    from geometry_msgs.msg import PoseStamped

    msg = PoseStamped(pose=_pose(position, q_wxyz))
    msg.header.frame_id = frame_id
    msg.header.stamp = _stamp(stamp_ns)
    return msg

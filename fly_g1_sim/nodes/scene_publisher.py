"""The visualisation topics of sim_node, over the pure :mod:`fly_g1_sim.scene`.

``ScenePublisher(node)`` creates, on ``node``:

* ``/tf`` (tf2_msgs/TFMessage, reliable, volatile): world -> pelvis and every jointed link, one message per
  policy call, stamped with the observation's sim time;
* ``/tf_static`` (tf2_msgs/TFMessage, latched): the fixed frames, once;
* ``/robot_description`` (std_msgs/String, latched): the G1 URDF with absolute ``file://`` mesh URIs, once;
* ``/fly_g1/terrain`` (visualization_msgs/MarkerArray, latched): the terrain, again whenever it changes
  (one message per terrain instance is built and kept, so resets on a known terrain cost nothing).

"Latched" is reliable + transient local, depth 1, as robot_state_publisher and tf2's static broadcaster do.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from fly_g1_sim.robot import build_model
from fly_g1_sim.scene import (
    FrameTree,
    TfCdrEncoder,
    marker_array_message,
    robot_description,
    static_tf_message,
    terrain_markers,
)
from fly_g1_sim.terrain import TerrainInstance

TOPIC_TF = "/tf"
TOPIC_TF_STATIC = "/tf_static"
TOPIC_ROBOT_DESCRIPTION = "/robot_description"
TOPIC_TERRAIN = "/fly_g1/terrain"


def latched_qos() -> Any:
    """Reliable, transient-local, depth 1: late subscribers (a visualiser, the recorder) get the last one."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )


class ScenePublisher:
    """Publishes the robot's TF tree, description and the terrain markers on a node's behalf."""

    def __init__(self, node: Any) -> None:
        from builtin_interfaces.msg import Time
        from geometry_msgs.msg import Point, TransformStamped
        from std_msgs.msg import String
        from tf2_msgs.msg import TFMessage
        from visualization_msgs.msg import Marker, MarkerArray

        self._marker_types = (MarkerArray, Marker, Point)
        self._time_cls = Time
        model, _ = build_model(None)  # robot only: same bodies and qpos layout as every terrain's model
        description = robot_description()
        self.tree = FrameTree(model, description)
        self.encoder = TfCdrEncoder(self.tree, TFMessage, TransformStamped)
        self.pub_tf = node.create_publisher(TFMessage, TOPIC_TF, 10)
        self.pub_static = node.create_publisher(TFMessage, TOPIC_TF_STATIC, latched_qos())
        self.pub_description = node.create_publisher(String, TOPIC_ROBOT_DESCRIPTION, latched_qos())
        self.pub_terrain = node.create_publisher(MarkerArray, TOPIC_TERRAIN, latched_qos())
        self.pub_static.publish(static_tf_message(self.tree, TFMessage, TransformStamped, Time()))
        self.pub_description.publish(String(data=description))
        self._terrain_key: tuple[str, int | None] | None = None
        self._terrain_msgs: dict[tuple[str, int | None], Any] = {}
        self.calls = 0
        self.seconds = 0.0
        """Wall time (s) spent in :meth:`publish_tf` over ``calls`` calls."""

    def publish_terrain(self, terrain: TerrainInstance) -> None:
        """Publish ``terrain``'s markers unless they are the ones last published."""
        key = (terrain.name, terrain.seed)
        if key == self._terrain_key:
            return
        if key not in self._terrain_msgs:
            self._terrain_msgs[key] = marker_array_message(
                terrain_markers(terrain), *self._marker_types, self._time_cls()
            )
        self.pub_terrain.publish(self._terrain_msgs[key])
        self._terrain_key = key

    def publish_tf(self, qpos: np.ndarray, stamp: Any) -> None:
        """Publish /tf for the state ``qpos`` (nq,) stamped ``stamp`` (builtin_interfaces/Time)."""
        t0 = time.perf_counter()
        self.pub_tf.publish(self.encoder.encode(qpos, stamp.sec, stamp.nanosec))
        self.seconds += time.perf_counter() - t0
        self.calls += 1

    def mean_ms(self) -> float:
        """Mean wall time (ms) of one :meth:`publish_tf` call so far (0 before the first)."""
        return 1e3 * self.seconds / self.calls if self.calls else 0.0

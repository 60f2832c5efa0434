"""Cost of sim_node's /tf per policy call: ScenePublisher.publish_tf on a real rclpy node (loopback DDS
profile from env.sh), with no subscriber and with one subscriber in the same process. Prints ms per call
(mean and p99) for the kinematics + CDR encoding alone and for the whole publish."""

from __future__ import annotations

import time

import numpy as np


def _stats(samples: list[float]) -> str:
    a = 1e3 * np.asarray(samples)
    return f"mean {a.mean():.3f} ms, p99 {np.percentile(a, 99):.3f} ms"


def main(calls: int = 2000) -> None:
    import rclpy
    from builtin_interfaces.msg import Time
    from tf2_msgs.msg import TFMessage

    from fly_g1_sim.nodes.scene_publisher import ScenePublisher
    from fly_g1_sim.runner import Simulator
    from fly_g1_sim.terrain import make_terrain

    sim = Simulator(make_terrain("flat"))
    sim.reset(speed=0.5)
    rclpy.init()
    node = rclpy.create_node("bench_tf")
    try:
        scene = ScenePublisher(node)
        stamp = Time(sec=1)
        fill = []
        for _ in range(calls):
            t0 = time.perf_counter()
            scene.encoder.encode(sim.data.qpos, stamp.sec, stamp.nanosec)
            fill.append(time.perf_counter() - t0)
        print(f"tf encode (kinematics + CDR, {len(scene.tree.children)} frames): {_stats(fill)}")
        for label, subscribe in (("no subscriber", False), ("one subscriber", True)):
            if subscribe:
                node.create_subscription(TFMessage, "/tf", lambda _m: None, 10)
            pub = []
            for _ in range(calls):
                t0 = time.perf_counter()
                scene.publish_tf(sim.data.qpos, stamp)
                pub.append(time.perf_counter() - t0)
            print(f"tf publish, {label}: {_stats(pub)}")
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

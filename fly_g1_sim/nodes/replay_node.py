"""replay_node: plays a bag back onto the graph's topics (like ``ros2 bag play``), /clock included.

Each recorded topic gets a publisher with the recorded reliability/durability (latched topics stay
latched); messages are published as the CDR bytes in the bag, at their recorded spacing divided by
``rate`` (0 = as fast as possible). /clock comes from the bag when recorded; otherwise it is synthesized
from the log times at ``clock_hz``. The bag is validated before anything is published: a malformed,
truncated or foreign bag is a one-line error naming the bag (a bag whose recorder was killed plays up to
its last complete chunk, with a warning). Nothing is written to the bag.
"""

from __future__ import annotations

import threading
import time

import yaml
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from fly_g1_sim.bag import BagError
from fly_g1_sim.bag.playback import check_rate, due_times, sorted_by_log_time
from fly_g1_sim.bag.qos import publisher_qos
from fly_g1_sim.bag.reader import open_bag
from fly_g1_sim.nodes.base import declare_parameters, run_node, usage
from fly_g1_sim.rosmsg import resolve_type

NAME = "replay_node"
PARAM_HELP = {
    "bag": "bag directory or .mcap file",
    "rate": "playback rate factor (0 = as fast as possible)",
    "topics": "only these topics (empty = all)",
    "start_delay": "[s] wait for discovery before playing",
    "wait_for_topics": "before playing, wait until these topics' publishers have matched a subscription",
    "wait_timeout": "[s] longest wait for wait_for_topics (then play anyway, with a warning)",
    "clock_hz": "[Hz] synthesized /clock rate if the bag has none (0 = off)",
    "qos_depth": "[messages] publisher history depth",
    "loop": "play again and again",
    "exit_when_done": "shut down after the last message",
}


class ReplayNode(Node):
    """Publishes a validated bag's messages (raw CDR) on their recorded timing, from a playback thread."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self.cfg = cfg = declare_parameters(self, "replay", NAME)
        if not cfg["bag"]:
            raise BagError("parameter 'bag' is empty: give the bag to play")
        self.rate = check_rate(float(cfg["rate"]))
        self.bag = open_bag(cfg["bag"])
        scans = self.bag.scan()  # validates every file before anything is published
        for s in scans:
            if s.problem:
                self.get_logger().warning(f"bag '{self.bag.path}': {s.path.name}: {s.problem}")
        wanted = {t for t in cfg["topics"] if t}
        types: dict[str, str] = {}
        qos: dict[str, list] = {}
        for s in scans:
            types.update(s.types)
            for topic, text in s.qos.items():
                qos.setdefault(topic, yaml.safe_load(text or "[]") or [])
        unknown = wanted - set(types)
        if unknown:
            raise BagError(f"bag '{self.bag.path}' has no topic(s) {sorted(unknown)}")
        self.topics = {t for t in types if not wanted or t in wanted}
        depth = int(cfg["qos_depth"])
        self.pubs = {
            t: self.create_publisher(resolve_type(types[t]), t, publisher_qos(qos.get(t, []), depth))
            for t in sorted(self.topics)
        }
        self.synth_clock = "/clock" not in self.topics and float(cfg["clock_hz"]) > 0
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if self.synth_clock else None
        self.published = 0
        self._stop = False
        self._thread = threading.Thread(target=self._play, name="bag_play", daemon=True)
        self._thread.start()
        self.get_logger().info(
            f"playing '{self.bag.path}' ({len(self.pubs)} topics, rate {self.rate or 'max'})"
        )

    def _publish_clock(self, t_ns: int) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        self.clock_pub.publish(msg)

    def _wait_for_subscribers(self, topics: list[str]) -> None:
        """Block until the publisher of each of ``topics`` has matched a subscription, at most
        ``wait_timeout`` seconds (then play anyway, with a warning)."""
        pubs = {**self.pubs, **({"/clock": self.clock_pub} if self.clock_pub is not None else {})}
        unknown = [t for t in topics if t not in pubs]
        if unknown:
            self.get_logger().warning(f"wait_for_topics: not played, not waited for: {unknown}")
        waiting = [pubs[t] for t in topics if t in pubs]
        end = time.monotonic() + float(self.cfg["wait_timeout"])
        while not self._stop:
            short = [p.topic_name for p in waiting if p.get_subscription_count() < 1]
            if not short:
                return
            if time.monotonic() >= end:
                self.get_logger().warning(f"playing although no subscription matched on {short}")
                return
            time.sleep(0.05)

    def _play(self) -> None:
        time.sleep(float(self.cfg["start_delay"]))
        topics = [t for t in self.cfg["wait_for_topics"] if t]
        if topics:
            self._wait_for_subscribers(topics)
        clock_period = 1e9 / float(self.cfg["clock_hz"]) if self.synth_clock else 0.0
        try:
            while not self._stop:
                start = time.perf_counter()
                last_clock = None
                messages = sorted_by_log_time(self.bag.messages(self.topics))
                for due, msg in due_times(messages, self.rate):
                    if self._stop:
                        return
                    delay = start + due - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
                    if self.synth_clock and (
                        last_clock is None or msg.log_time_ns - last_clock >= clock_period
                    ):
                        last_clock = msg.log_time_ns
                        self._publish_clock(msg.log_time_ns)
                    self.pubs[msg.topic].publish(msg.data)
                    self.published += 1
                if not self.cfg["loop"]:
                    break
        except Exception as exc:  # a context shut down under us, or a bag error mid-file
            if not self._stop:
                self.get_logger().error(f"playback stopped: {exc}")
        finally:
            self.get_logger().info(f"played {self.published} messages from '{self.bag.path}'")
            if self.cfg["exit_when_done"] and not self._stop:
                time.sleep(0.5)  # let DDS deliver the last messages
                self.context.try_shutdown()

    def destroy_node(self) -> None:
        self._stop = True
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """``ros2 bag play`` / ``ros2 run fly_g1_sim replay_node``: ``args`` is the command line (default
    ``sys.argv``)."""
    return run_node(
        NAME, ReplayNode, lambda: usage(NAME, __doc__.split("\n\n")[0], "replay", NAME, PARAM_HELP), args
    )

"""intervention_node: the study's interventions as ROS services, and their start/end events.

Services (public; names in fly_g1_policy.intervention_names):
  /fly_g1/intervention/motor_state_reset (std_srvs/srv/SetBool): while true, policy_node sets h = 0 before
      every policy call; false restores normal operation. The reply says what is now in force.
  /fly_g1/intervention/substitute (fly_g1_msgs/srv/Substitute): one of depth_neg | depth_pos | depth_alt |
      zero_upstream | zero_motor_state | zero_input for calls = 1 (next call), N, or -1 (until cleared);
      kind "clear" ends it. Unknown kinds or bad durations get an error reply listing the valid ones and
      change nothing.
  /fly_g1/intervention/probe (fly_g1_msgs/srv/Probe): Delta = ||pi(I(xi)) - pi(xi)||_inf per substitution
      (eq. 5) at the inputs of the latest policy call, as counterfactual calls; the rollout is untouched.
Requests counted per service (received / rejected here) on ~/input_stats (std_srvs/srv/Trigger, JSON).
Interface to policy_node: each request is validated here, then forwarded to its twin service
/fly_g1/policy/{motor_state_reset,substitute,probe} (policy_node applies it and answers what is in force;
the reply is passed back). The forwarding clients live on a hidden helper node `_intervention_node_client`
spun on its own single-threaded executor thread, so a service callback can wait for the policy's answer.
Events: policy_node publishes every change of what it applies on /fly_g1/intervention/state
(fly_g1_msgs/msg/InterventionState, latched, exact steps); this node turns each change into
fly_g1_msgs/msg/EpisodeEvent INTERVENTION_START / INTERVENTION_END on /fly_g1/events (latched, as
sim_node), reason = the intervention's name (motor_state_reset or the substitution kind), step / time /
stamp = the first call it acted on (START) or the last one + 1 (END), terrain / speed / yaw / seed from the
latest RESET event.
"""

from __future__ import annotations

import threading

from fly_g1_msgs.msg import EpisodeEvent as EpisodeEventMsg
from fly_g1_msgs.msg import InterventionState
from fly_g1_msgs.srv import Probe, Substitute
from rclpy.client import Client
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import SetBool

from fly_g1_policy import intervention_names as names
from fly_g1_policy.intervention import Applied, InterventionError, valid_kinds, validate_request
from fly_g1_policy.intervention_events import Condition, InterventionEvent, InterventionEvents
from fly_g1_sim.bridge import TOPIC_EVENTS, TOPIC_INTERVENTION, episode_event, stamp_to_sec
from fly_g1_sim.events import EpisodeEvent
from fly_g1_sim.input_ranges import InputCounters
from fly_g1_sim.nodes.base import (
    create_helper_node,
    create_input_stats_service,
    declare_parameters,
    run_node,
    spin_with_helper,
    usage,
)

NAME = "intervention_node"
PARAM_HELP = {
    "publish_events": "publish every intervention start/end on /fly_g1/events",
    "policy_timeout": "[s] wait for policy_node's service and its answer",
}


def latched(depth: int) -> QoSProfile:
    """Reliable, transient-local QoS keeping ``depth`` messages (as sim_node's /fly_g1/events)."""
    return QoSProfile(
        depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )


class InterventionNode(Node):
    """The public intervention services, forwarded to policy_node, and their start/end events
    (bookkeeping in :class:`~fly_g1_policy.intervention_events.InterventionEvents`)."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self.cfg = declare_parameters(self, "intervention", NAME)
        self.timeout = float(self.cfg["policy_timeout"])
        self.events = InterventionEvents()
        self.pub_events = self.create_publisher(EpisodeEventMsg, TOPIC_EVENTS, latched(100))
        self.create_subscription(EpisodeEventMsg, TOPIC_EVENTS, self._on_event, latched(100))
        self.create_subscription(InterventionState, TOPIC_INTERVENTION, self._on_state, latched(10))
        self.client_node = create_helper_node(self, "client")
        self._policy_clients: dict[type, Client] = {
            SetBool: self.client_node.create_client(SetBool, names.POLICY_SRV_MOTOR_STATE_RESET),
            Substitute: self.client_node.create_client(Substitute, names.POLICY_SRV_SUBSTITUTE),
            Probe: self.client_node.create_client(Probe, names.POLICY_SRV_PROBE),
        }
        self.create_service(SetBool, names.SRV_MOTOR_STATE_RESET, self._srv_reset)
        self.create_service(Substitute, names.SRV_SUBSTITUTE, self._srv_substitute)
        self.create_service(Probe, names.SRV_PROBE, self._srv_probe)
        self.counters = InputCounters()
        self.counters.declare("motor_state_reset", "substitute", "probe")
        create_input_stats_service(self, self.counters)
        self.get_logger().info(f"{NAME} started with {self.cfg}")

    # ------------------------------------------------------------------ forwarding
    def _forward(self, srv_type: type, request):
        """policy_node's answer to ``request`` on the twin service, or an error text."""
        client = self._policy_clients[srv_type]
        if not client.wait_for_service(timeout_sec=self.timeout):
            return None, f"policy_node not available (service {client.srv_name} not found)"
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(self.timeout):
            future.cancel()
            return None, f"no answer from {client.srv_name} within {self.timeout:g} s"
        return future.result(), ""

    def _relay(self, srv_type: type, req, res):
        """Forward ``req``; copy the policy's success/message into ``res`` (or the forwarding error)."""
        answer, error = self._forward(srv_type, req)
        if answer is None:
            res.success, res.message = False, error
        else:
            res.success, res.message = answer.success, answer.message
        return res

    def _srv_reset(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.counters.received("motor_state_reset")
        return self._relay(SetBool, req, res)

    def _srv_substitute(self, req: Substitute.Request, res: Substitute.Response) -> Substitute.Response:
        res.valid_kinds = list(valid_kinds())
        self.counters.received("substitute")
        try:
            validate_request(req.kind, int(req.calls))
        except InterventionError as exc:
            self.counters.rejected("substitute")
            res.success, res.message = False, f"{exc}; nothing changed"
            return res
        return self._relay(Substitute, req, res)

    def _srv_probe(self, req: Probe.Request, res: Probe.Response) -> Probe.Response:
        self.counters.received("probe")
        answer, error = self._forward(Probe, req)
        if answer is None:
            res.success, res.message = False, error
            return res
        return answer

    # ------------------------------------------------------------------ events
    def _on_event(self, msg: EpisodeEventMsg) -> None:
        condition = Condition(msg.terrain, msg.speed, msg.yaw_offset, msg.seed)
        self.events.on_episode_event(msg.kind, condition)

    def _on_state(self, msg: InterventionState) -> None:
        applied = Applied(bool(msg.motor_state_reset), str(msg.substitution))
        for event in self.events.on_state(applied, int(msg.step), stamp_to_sec(msg.header.stamp)):
            self._publish_event(event)

    def _publish_event(self, event: InterventionEvent) -> None:
        what = "start" if event.kind == EpisodeEvent.INTERVENTION_START else "end"
        self.get_logger().info(
            f"intervention {event.name} {what} at step {event.step} (t={event.time:.3f} s)"
        )
        if not self.cfg["publish_events"]:
            return
        c = event.condition
        ev = episode_event(
            EpisodeEventMsg, event.kind, event.name, c.terrain, c.speed, c.yaw_offset, c.seed, event.step,
            event.time,
        )  # fmt: skip
        self.pub_events.publish(ev)

    def destroy_node(self) -> None:
        self.client_node.destroy_node()
        super().destroy_node()


def spin(node: InterventionNode) -> None:
    """Spin ``node`` here and its helper node ``client_node`` in a second thread."""
    spin_with_helper(node, node.client_node, "policy_clients")


def main(args: list[str] | None = None) -> int:
    """``ros2 run fly_g1_sim intervention_node``: ``args`` is the command line (default ``sys.argv``)."""
    return run_node(
        NAME,
        InterventionNode,
        lambda: usage(NAME, __doc__.split("\n\n")[0], "intervention", NAME, PARAM_HELP),
        args,
        spin=spin,
    )

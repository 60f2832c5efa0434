"""Whether a node's output topic has publishers besides the node itself (no ROS: the caller passes the
graph's publisher names).

Two sim_nodes or two policy_nodes on one domain drive one robot with two sources, and nothing in a
message says so; :class:`PublisherWatch` gives the text to warn with when the set of other publishers
of the topic changes (appears, grows, shrinks) and when the last of them is gone.
"""

from __future__ import annotations

from collections.abc import Iterable


class PublisherWatch:
    """The other publishers of ``topic`` besides the node named ``own`` (fully qualified)."""

    def __init__(self, topic: str, own: str) -> None:
        self.topic, self.own = topic, own
        self.others: tuple[str, ...] = ()

    def update(self, publishers: Iterable[str]) -> str | None:
        """``publishers``: the fully qualified node name of each publisher of the topic now (this node
        among them, once per publisher); the warning text when the others changed, else None."""
        names = list(publishers)
        if self.own in names:
            names.remove(self.own)  # one of them is this node's (another node may carry the same name)
        others = tuple(sorted(names))
        if others == self.others:
            return None
        self.others = others
        if not others:
            return f"{self.topic}: no other publisher any more"
        return (
            f"{len(others)} other publisher(s) of {self.topic} besides this node: {', '.join(others)} "
            "(a second node of the same kind on this ROS_DOMAIN_ID? the robot gets two sources)"
        )

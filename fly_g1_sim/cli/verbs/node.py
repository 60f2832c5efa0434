"""`ros2 node list`."""

from __future__ import annotations

from fly_g1_sim.cli.graph import cli_node, is_hidden, settle_discovery


def add_parser(sub) -> None:
    p = sub.add_parser("node", help="inspect nodes")
    nsub = p.add_subparsers(dest="node_verb", metavar="verb")
    lp = nsub.add_parser("list", help="list running nodes")
    lp.add_argument("-a", "--all", action="store_true", help="include hidden nodes")
    lp.set_defaults(func=list_nodes)


def list_nodes(args) -> int:
    with cli_node("node") as node:
        me = node.get_name()

        def names() -> list[str]:
            found = node.get_node_names_and_namespaces()
            return sorted((ns.rstrip("/") + "/" + n) for n, ns in found if n != me)

        def lister() -> list[str]:
            # Node names come from each peer's ros_discovery_info, which can arrive seconds after its
            # services: a listing is complete once every node that serves ~/get_type_description (every
            # Jazzy node) is named. Our own node is known at once and left out.
            listed = names()
            serving = {s[: -len("/get_type_description")] for s, _ in node.get_service_names_and_types()}
            serving = {s for s in serving if s.rsplit("/", 1)[-1] != me and s}
            return listed if serving <= set(listed) else []

        settle_discovery(node, lister, maximum=10.0)
        for name in names():
            if args.all or not is_hidden(name):
                print(name)
    return 0

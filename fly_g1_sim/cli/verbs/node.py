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

        def lister() -> list[str]:
            # Our own node is known at once; leaving it out makes the settle wait for real peers.
            names = node.get_node_names_and_namespaces()
            me = node.get_name()
            return sorted((ns.rstrip("/") + "/" + n) for n, ns in names if n != me)

        for name in settle_discovery(node, lister):
            if args.all or not is_hidden(name):
                print(name)
    return 0

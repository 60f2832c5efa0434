"""`ros2 service list [-t]` and `ros2 service call <service> <type> ['<yaml>']`."""

from __future__ import annotations

from fly_g1_sim.cli.graph import cli_node, is_hidden, settle_discovery, spin_for, wait_for
from fly_g1_sim.rosmsg import InterfaceError, parse_yaml_values, resolve_type, set_fields, type_string


def add_parser(sub) -> None:
    p = sub.add_parser("service", help="list and call services")
    ssub = p.add_subparsers(dest="service_verb", metavar="verb")
    lp = ssub.add_parser("list", help="list available services")
    lp.add_argument("-t", "--show-types", action="store_true", help="show the service types")
    lp.add_argument("-a", "--include-hidden-services", action="store_true")
    lp.set_defaults(func=list_services)
    cp = ssub.add_parser("call", help="call a service")
    cp.add_argument("service_name", help="e.g. /fly_g1/intervention/motor_state_reset")
    cp.add_argument("service_type", help="e.g. std_srvs/srv/SetBool")
    cp.add_argument("values", nargs="?", default="", help='request as YAML, e.g. "{data: true}"')
    cp.add_argument("-r", "--rate", type=float, help="repeat the call at this rate [Hz]")
    cp.add_argument(
        "--timeout",
        type=float,
        default=10.0,
        help="seconds to wait for the service and for its reply (default 10)",
    )
    cp.set_defaults(func=call_service)


def list_services(args) -> int:
    with cli_node("service") as node:

        def lister() -> list[tuple[str, tuple[str, ...]]]:
            return sorted((n, tuple(t)) for n, t in node.get_service_names_and_types())

        for name, types in settle_discovery(node, lister):
            if is_hidden(name) and not args.include_hidden_services:
                continue
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def call_service(args) -> int:
    srv_cls = resolve_type(args.service_type, kind="srv")
    if not hasattr(srv_cls, "Request"):
        raise InterfaceError(f"'{args.service_type}' is not a service type")
    request = set_fields(srv_cls.Request(), parse_yaml_values(args.values))
    name = args.service_name if args.service_name.startswith("/") else "/" + args.service_name
    with cli_node("service_call") as node:
        client = node.create_client(srv_cls, name)
        try:
            if not client.wait_for_service(timeout_sec=args.timeout):
                raise LookupError(f"service '{name}' not available after {args.timeout:g} s")
            ours = type_string(srv_cls)
            others = [
                t for n, types in node.get_service_names_and_types() if n == name for t in types if t != ours
            ]
            if others:
                raise LookupError(f"service '{name}' has type {', '.join(others)}, not {ours}")
            while True:
                print(f"requester: making request: {request!r}\n")
                future = client.call_async(request)
                wait_for(node, future.done, args.timeout)
                if not future.done():
                    raise LookupError(f"no response from '{name}' within {args.timeout:g} s")
                print("response:")
                print(repr(future.result()))
                print()
                if not args.rate:
                    return 0
                spin_for(node, 1.0 / args.rate)
        finally:
            node.destroy_client(client)

"""`ros2 param list [node] | get <node> <name> | set <node> <name> <value> | dump <node>`, as ros2cli.

Through the standard parameter services every rclpy node serves (``<node>/list_parameters``,
``get_parameters``, ``set_parameters``). Values on the command line are YAML, as in ros2cli (``0.5`` a
double, ``5`` an integer, ``true`` a boolean, anything else a string). ``set`` prints ``Set parameter
successful`` or ``Setting parameter failed: <reason>`` (on stderr, exit status 1).
"""

from __future__ import annotations

import sys
from typing import Any

import yaml

from fly_g1_sim.cli.graph import cli_node, is_hidden, settle_discovery, wait_for

TYPE_WORDS = {
    1: "Boolean value is",
    2: "Integer value is",
    3: "Double value is",
    4: "String value is",
    5: "Byte values are",
    6: "Boolean values are",
    7: "Integer values are",
    8: "Double values are",
    9: "String values are",
}
"""ros2cli's words for a value of each rcl_interfaces ParameterType (1 = PARAMETER_BOOL ...)."""


def add_parser(sub) -> None:
    p = sub.add_parser("param", help="list, get, set and dump node parameters")
    psub = p.add_subparsers(dest="param_verb", metavar="verb")
    lp = psub.add_parser("list", help="list the parameters of a node (or of every node)")
    lp.add_argument("node_name", nargs="?", help="e.g. /sim_node (default: every node)")
    lp.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the services")
    lp.set_defaults(func=list_params)
    gp = psub.add_parser("get", help="print a parameter's value")
    gp.add_argument("node_name")
    gp.add_argument("parameter_name")
    gp.add_argument("--timeout", type=float, default=10.0)
    gp.set_defaults(func=get_param)
    sp = psub.add_parser("set", help="set a parameter")
    sp.add_argument("node_name")
    sp.add_argument("parameter_name")
    sp.add_argument("value", help="YAML value, e.g. 600, 0.5, true, lockstep")
    sp.add_argument("--timeout", type=float, default=10.0)
    sp.set_defaults(func=set_param)
    dp = psub.add_parser("dump", help="print every parameter of a node as a parameter file (YAML)")
    dp.add_argument("node_name")
    dp.add_argument("--timeout", type=float, default=10.0)
    dp.set_defaults(func=dump_params)


def _absolute(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def _call(node: Any, srv_type: Any, name: str, request: Any, timeout: float) -> Any:
    """The answer of service ``name``; LookupError when it is absent or does not answer in ``timeout``."""
    client = node.create_client(srv_type, name)
    try:
        if not client.wait_for_service(timeout_sec=timeout):
            raise LookupError(f"node not found: no {name} service within {timeout:g} s")
        future = client.call_async(request)
        wait_for(node, future.done, timeout)
        if not future.done():
            raise LookupError(f"no answer from {name} within {timeout:g} s")
        return future.result()
    finally:
        node.destroy_client(client)


def _names(node: Any, target: str, timeout: float) -> list[str]:
    from rcl_interfaces.srv import ListParameters

    res = _call(node, ListParameters, f"{target}/list_parameters", ListParameters.Request(), timeout)
    return sorted(res.result.names)


def _values(node: Any, target: str, names: list[str], timeout: float) -> list[Any]:
    from rcl_interfaces.srv import GetParameters

    res = _call(node, GetParameters, f"{target}/get_parameters", GetParameters.Request(names=names), timeout)
    return list(res.values)


def _nodes(node: Any) -> list[str]:
    """Every visible node serving list_parameters, once discovery has settled."""

    def lister() -> list[str]:
        suffix = "/list_parameters"
        return sorted(n[: -len(suffix)] for n, _ in node.get_service_names_and_types() if n.endswith(suffix))

    me = "/" + node.get_name()
    return [n for n in settle_discovery(node, lister) if n != me and not is_hidden(n)]


def list_params(args) -> int:
    with cli_node("param") as node:
        targets = [_absolute(args.node_name)] if args.node_name else _nodes(node)
        for target in targets:
            names = _names(node, target, args.timeout)
            if not args.node_name:
                print(f"{target}:")
            for name in names:
                print(f"  {name}")
    return 0


def get_param(args) -> int:
    from rclpy.parameter import parameter_value_to_python

    target = _absolute(args.node_name)
    with cli_node("param") as node:
        (value,) = _values(node, target, [args.parameter_name], args.timeout) or [None]
    if value is None or value.type == 0:
        sys.stderr.write("Parameter not set.\n")
        return 1
    print(f"{TYPE_WORDS[value.type]}: {parameter_value_to_python(value)}")
    return 0


def set_param(args) -> int:
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import get_parameter_value

    target = _absolute(args.node_name)
    request = SetParameters.Request(
        parameters=[Parameter(name=args.parameter_name, value=get_parameter_value(args.value))]
    )
    with cli_node("param") as node:
        res = _call(node, SetParameters, f"{target}/set_parameters", request, args.timeout)
    (result,) = res.results
    if result.successful:
        print("Set parameter successful" + (f": {result.reason}" if result.reason else ""))
        return 0
    sys.stderr.write("Setting parameter failed" + (f": {result.reason}" if result.reason else "") + "\n")
    return 1


def dump_params(args) -> int:
    from rclpy.parameter import parameter_value_to_python

    target = _absolute(args.node_name)
    with cli_node("param") as node:
        names = _names(node, target, args.timeout)
        values = _values(node, target, names, args.timeout)
    params = {name: parameter_value_to_python(v) for name, v in zip(names, values, strict=True)}
    sys.stdout.write(yaml.safe_dump({target: {"ros__parameters": params}}, default_flow_style=False))
    return 0

"""``python -m fly_g1_sim.ray_node start ...``: Ray's own ``ray start`` command, keeping a loopback
``--node-ip-address`` / ``--address`` as given.

On Linux ``ray start`` replaces 127.0.0.1 / localhost by the machine's outward address before it starts
a node, and its servers then listen on every interface. With the address kept, a node whose IP is
127.0.0.1 binds every server to 127.0.0.1 (``test/test_ray_executor.py`` checks the listening sockets).
Drivers get the same rule from :func:`fly_g1_sim.ray_cluster.connect`.
"""

from __future__ import annotations

import sys


def keep_loopback() -> None:
    """Make Ray keep 127.0.0.1 / localhost addresses instead of resolving them to the outward address."""
    import ray._private.services as services

    services.resolve_ip_for_localhost = lambda host: host


def main(argv: list[str] | None = None) -> int:
    """Run ``ray <argv>`` (e.g. ``start --head ...``) with :func:`keep_loopback`; returns its exit code."""
    keep_loopback()
    from ray.scripts.scripts import main as ray_main

    sys.argv = ["ray", *(sys.argv[1:] if argv is None else argv)]
    try:
        ray_main()
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


if __name__ == "__main__":
    sys.exit(main())

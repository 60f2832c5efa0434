"""Node parameter defaults from config/<file>.yaml, readable without ROS (the pure cores use them too).

Parameter defaults live in ROS parameter files (``config/<name>.yaml``, the ``ros__parameters`` mapping
under the node's name); ``--ros-args --params-file`` or ``-p`` override them as usual.
"""

from __future__ import annotations

from typing import Any

from fly_g1_sim.typed_config import load, to_dict


def node_defaults(config_name: str, node_name: str) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node_name`` in ``config/<config_name>.yaml``."""
    data = to_dict(load(config_name))
    try:
        return dict(data[node_name]["ros__parameters"])
    except (KeyError, TypeError):
        raise KeyError(f"config/{config_name}.yaml has no '{node_name}: ros__parameters:' section") from None

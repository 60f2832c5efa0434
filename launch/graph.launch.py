"""The whole fly_g1 graph: sim_node, policy_node, intervention_node (and recorder_node on request).

The graph ends when sim_node exits, or when any node exits with an error (e.g. policy_node with a
checkpoint it cannot load); the launch then reports the failure.

Works with the real ``ros2 launch`` (launch_ros, via generate_launch_description) and with fly_g1's own
``ros2 launch`` where launch_ros is not installed (it reads GRAPH and ARGUMENTS below).

    ros2 launch fly_g1_sim graph.launch.py mode:=lockstep controller:=t_graph terrain:=rough speed:=0.5
"""

import os

try:  # source checkout or colcon install: the parameter files sit beside this launch directory
    from fly_g1_sim.config import config_dir

    CONFIG = str(config_dir())
except Exception:
    CONFIG = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "config")

ARGUMENTS = {
    "mode": {"default": "lockstep", "description": "sim_node mode: lockstep | realtime"},
    "controller": {"default": "t_graph", "description": "policy_node controller: t_graph | reference | hold"},
    "checkpoint": {"default": "", "description": "ONNX checkpoint for the controller (empty: default)"},
    "terrain": {"default": "flat", "description": "terrain instance (config/terrains.yaml)"},
    "speed": {"default": "0.5", "description": "forward speed command [m/s]"},
    "yaw_offset": {"default": "0.0", "description": "initial yaw offset [rad]"},
    "max_steps": {"default": "600", "description": "policy periods per episode (0 = unlimited)"},
    "exit_when_done": {"default": "false", "description": "end the graph when the episode ends"},
    "start_paused": {"default": "false", "description": "start sim_node paused (un-pause with ~/set_pause)"},
    "record": {"default": "false", "description": "also start recorder_node"},
}

GRAPH = [
    {
        "package": "fly_g1_sim",
        "executable": "sim_node",
        "name": "sim_node",
        "required": True,
        "parameters": [os.path.join(CONFIG, "sim.yaml")],
        "overrides": {
            "mode": "$(var mode)",
            "terrain": "$(var terrain)",
            "speed": "$(var speed)",
            "yaw_offset": "$(var yaw_offset)",
            "max_steps": "$(var max_steps)",
            "exit_when_done": "$(var exit_when_done)",
            "start_paused": "$(var start_paused)",
        },
    },
    {
        "package": "fly_g1_sim",
        "executable": "policy_node",
        "name": "policy_node",
        "parameters": [os.path.join(CONFIG, "policy.yaml")],
        "overrides": {
            "controller": "$(var controller)",
            "checkpoint": "$(var checkpoint)",
            "command_vx": "$(var speed)",
        },
    },
    {
        "package": "fly_g1_sim",
        "executable": "intervention_node",
        "name": "intervention_node",
        "parameters": [os.path.join(CONFIG, "intervention.yaml")],
    },
    {
        "package": "fly_g1_sim",
        "executable": "recorder_node",
        "name": "recorder_node",
        "parameters": [os.path.join(CONFIG, "recorder.yaml")],
        "condition": "$(var record)",
    },
]


def generate_launch_description():
    """launch_ros form of GRAPH (used by the real `ros2 launch`)."""
    from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
    from launch.conditions import IfCondition
    from launch.event_handlers import OnProcessExit
    from launch.events import Shutdown
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    from launch import LaunchDescription

    def on_exit(event, _context):
        """Any node's failure ends the graph (as fly_g1's own ``ros2 launch`` does)."""
        if event.returncode != 0:
            return [EmitEvent(event=Shutdown(reason=f"{event.action.name} exited with {event.returncode}"))]
        return None

    def sub(value):
        if isinstance(value, str) and value.startswith("$(var ") and value.endswith(")"):
            return LaunchConfiguration(value[6:-1])
        return value

    actions = [
        DeclareLaunchArgument(k, default_value=v["default"], description=v["description"])
        for k, v in ARGUMENTS.items()
    ]
    for entry in GRAPH:
        params = [
            *list(entry.get("parameters", [])),
            {k: sub(v) for k, v in entry.get("overrides", {}).items()},
        ]
        node = Node(
            package=entry["package"],
            executable=entry["executable"],
            name=entry.get("name"),
            parameters=params,
            output="screen",
            condition=IfCondition(sub(entry["condition"])) if "condition" in entry else None,
        )
        actions.append(node)
        if entry.get("required"):
            actions.append(
                RegisterEventHandler(OnProcessExit(target_action=node, on_exit=[EmitEvent(event=Shutdown())]))
            )
        else:
            actions.append(RegisterEventHandler(OnProcessExit(target_action=node, on_exit=on_exit)))
    return LaunchDescription(actions)

"""ament_python package fly_g1_sim: the fly_g1 node graph and its pure-Python cores.

`ros2 run fly_g1_sim <exe>` finds the console scripts below in lib/fly_g1_sim (setup.cfg).
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "fly_g1_sim"

NODES = {
    "sim_node": "fly_g1_sim.nodes.sim_node:main",
    "policy_node": "fly_g1_policy.nodes.policy_node:main",
    "intervention_node": "fly_g1_policy.nodes.intervention_node:main",
    "recorder_node": "fly_g1_sim.nodes.recorder_node:main",
    "replay_node": "fly_g1_sim.nodes.replay_node:main",
    "foxglove_bridge": "fly_g1_sim.nodes.foxglove_bridge:main",
    "unitree_bridge": "fly_g1_sim.nodes.unitree_bridge:main",
    "unitree_sim_node": "fly_g1_sim.nodes.unitree_sim_node:main",
    "fly-g1": "fly_g1_study.main:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(
        include=[
            "fly_g1_sim",
            "fly_g1_sim.*",
            "fly_g1_policy",
            "fly_g1_policy.*",
            "fly_g1_study",
            "fly_g1_study.*",
        ]
    ),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
        (f"share/{PACKAGE}/models", glob("models/*.onnx") + glob("models/*.json")),
        (f"share/{PACKAGE}/ros", glob("ros/*.xml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="fly_g1 maintainers",
    maintainer_email="maintainers@fly-g1.dev",
    description="Fly-inspired recurrent controller on a simulated Unitree G1 (ROS 2 Jazzy, MuJoCo).",
    license="Apache-2.0",
    entry_points={"console_scripts": [f"{name} = {target}" for name, target in NODES.items()]},
)

"""rosbag2-compatible bags (MCAP storage, CDR serialization): writing, reading, recovery, replay checks.

Pure cores (no DDS): :mod:`.writer` writes bags (:mod:`.mcap_file` each MCAP file, in bounded memory),
:mod:`.reader` opens and validates them (also bags whose recorder was killed), :mod:`.recover` rewrites a
killed bag into a complete one, :mod:`.info` formats ``ros2 bag info``, :mod:`.playback` schedules
``ros2 bag play``, :mod:`.exact` checks an exact replay.
The ROS nodes are :mod:`fly_g1_sim.nodes.recorder_node` and :mod:`fly_g1_sim.nodes.replay_node`.
"""

from __future__ import annotations


class BagError(RuntimeError):
    """A bag that cannot be written or read; the message names the bag and what is wrong."""


METADATA_FILE = "metadata.yaml"
STORAGE_ID = "mcap"
SERIALIZATION = "cdr"
SCHEMA_ENCODING = "ros2msg"
MCAP_PROFILE = "ros2"
CUSTOM_DATA_RECORD = "fly_g1_custom_data"
"""Name of the MCAP Metadata record, written first in every file, that holds the bag's ``custom_data``
(also in metadata.yaml): a lone or truncated .mcap file still says what it recorded (e.g. the controller)."""

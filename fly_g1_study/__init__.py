"""The study: protocol (planned runs), back ends (headless runner, ROS graph), records, analysis, report.

Layout of a study directory (``results/study`` by default):
    protocol.json          written before the run: planned runs, seeds, checkpoint hashes, commit, config
    results.jsonl          one line per finished planned run (see :data:`records.ROW_FIELDS`)
    probes.jsonl           one line per probe state: run id, step, kinds, delta (eq. 5)
    episodes/<run_id>.npz  the episode's arrays (see :data:`records.ARRAY_FIELDS`)
"""

from fly_g1_sim.typed_config import register_schemas as _register_schemas
from fly_g1_study.schemas import CONFIG_SCHEMAS as _CONFIG_SCHEMAS

_register_schemas(_CONFIG_SCHEMAS)

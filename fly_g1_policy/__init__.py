"""fly_g1_policy: the controllers (T_graph, R1, the pretrained walker) and their training; registers the
schemas of its config files with the typed loader."""

from fly_g1_policy.schemas import CONFIG_SCHEMAS as _CONFIG_SCHEMAS
from fly_g1_sim.typed_config import register_schemas as _register_schemas

_register_schemas(_CONFIG_SCHEMAS)

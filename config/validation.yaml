# Checkpoint selection for R1 (python -m fly_g1_policy.rl.select): the study's terrains and speeds, but
# never the evaluation's yaw offsets (config/protocol.yaml) or terrain seeds (config/terrains.yaml), the
# training seeds (rl.yaml episode.terrain_seeds) or the default unseen seeds of rl.evaluate.
# Slopes and stairs are fixed geometry that no seed changes: there only the yaw offsets differ.
yaw_offsets: [-0.075, -0.025, 0.025, 0.075]   # rad, initial base yaw
seeds: [6000, 6001]              # random terrains (rough, discrete steps): yaw offset k uses seeds[k % 2]

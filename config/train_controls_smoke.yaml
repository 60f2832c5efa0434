# A tiny variant of train_smoke.yaml (base) for the controls' tests (config/controls_smoke.yaml): two
# iterations, a snapshot after each.
base: train_smoke
iterations: 2
snapshot_every: 1

# A tiny variant of controls.yaml (base) for tests: two graph arms of the smoke core, one seed, a few
# study runs and no unseen seeds.
base: controls
train_config: train_controls_smoke
validation_config: validation_smoke
seeds: [0]
arms:
  - name: t_graph
    label: connectome-shaped (T_graph)
    changes: {control: {name: connectome}}
  - name: no_recurrence
    label: no recurrence (W = 0)
    changes: {control: {name: no_recurrence}}
runs_dir: runs/controls_smoke
models_dir: runs/controls_smoke/models
output: results/controls_smoke
unseen: 0
study_only: flat-0.5-+0.00
workers: 1
bootstrap: 100

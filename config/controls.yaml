# Resource-matched controls (docs/controls.md): `make controls` = `fly-g1 controls`.
# Every arm is distilled from the same R1 by the same config (train_config: the same rollouts, samples and
# gradient steps), from its own initialisation; an arm differs only by its core. Each is then picked on the
# validation suite and evaluated under the study's protocol (63 conditions, h = 0 before every call, probes)
# and on unseen seeds of the random terrains.
train_config: train_controls
study_config: study_controls
validation_config: validation
seeds: [0, 1]                    # k: training seed 1000 + k, core_init_seed k, the control's graph seed k
arms:                            # table order; changes are merged over train_config
  - name: t_graph
    label: connectome-shaped (T_graph)
    changes: {control: {name: connectome}}
  - name: random_ei
    label: random E/I graph
    changes: {control: {name: random_ei}}
  - name: rewired
    label: degree-preserving rewire
    changes: {control: {name: rewired}}
  - name: gru
    label: dense GRU (matched parameters)
    changes: {core_kind: gru}
  - name: no_recurrence
    label: no recurrence (W = 0)
    changes: {control: {name: no_recurrence}}
  - name: half                   # scale: a random half of each class's states and the edges among them
    label: connectome-shaped, half the states
    changes: {control: {name: subsampled, options: {fraction: 0.5}}}
  - name: quarter
    label: connectome-shaped, a quarter of the states
    changes: {control: {name: subsampled, options: {fraction: 0.25}}}
runs_dir: runs/controls
models_dir: models/controls
output: results/controls
unseen: 3                        # unseen seeds per random terrain
workers: 2
confidence: 0.95
bootstrap: 2000

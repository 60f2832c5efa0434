# Stage 4 of the student from R1 (issue 17): the shipped student (stage 3, train_r1_refine.yaml) re-distilled
# from the reference with the stairs residual (models/r1.onnx), with the observation read at x_t.
#   python -m fly_g1_policy.train --config train_r1_stairs --out runs/t_graph_r1_stairs
# A variant of train_r1_refine.yaml (base) that changes only what is listed here. Snapshots every
# snapshot_every iterations; which one ships (or an average of several, python -m fly_g1_policy.train.average)
# is decided by python -m fly_g1_policy.rl.select --controller t_graph.
base: train_r1_refine
seed: 8
teacher_checkpoint: models/r1.onnx # R1 with the stairs residual
init_from: models/t_graph.onnx     # the student this stage re-distils (stage 3's pick)
lineage:
  - runs/t_graph/state.pt
  - runs/t_graph_takeover/state.pt
  - runs/t_graph_refine/state.pt
  - runs/t_graph_phase/state.pt
  - runs/t_graph_r1/state.pt
  - runs/t_graph_r1_focus/state.pt
  - runs/t_graph_r1_refine/state.pt
iterations: 40
max_wall_hours: 0.5
rollout:                           # a quarter of the episodes upstairs, where the teacher now climbs
  terrains: {flat: 0.1, rough: 0.15, uphill: 0.15, downhill: 0.1, upstairs: 0.25, downstairs: 0.1, discrete_steps: 0.15}
learner:
  lr: 5.0e-5                       # half of stage 3's: consecutive snapshots differ less

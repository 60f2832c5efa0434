# The study protocol (paper "Evaluation"; issue 7): `fly-g1 study`. Terrains, speeds and yaw offsets come from
# config/terrains.yaml and config/protocol.yaml (one source of truth for the conditions).
output: results/study            # study directory (relative to the checkout)
controllers:
  t_graph: ""                    # checkpoint; empty = config/models.yaml t_graph
  reference: ""                  # the reference walker (from its package)
runs:
  intact: [t_graph, reference]   # every terrain x speed x yaw offset
  reset:                         # motor-state reset (h = 0 before every call)
    controller: t_graph
    yaw_offsets: [0.0]           # the study: nominal yaw only (21 runs)
probes:
  controller: t_graph
  yaw_offsets: [0.0]             # probe the intact nominal-yaw trajectories (21 runs)
  every: 50                      # calls: steps 0, 50, 100, ... (the study: 252 states, 1,512 calls)
  depth_value: 0.5               # magnitude of the depth substitutions (normalised units)
workers: 2                       # headless back end: processes (0 = in-process); --executor ray: CPUs of its head
ray:                             # `fly-g1 study --executor ray` (docs/ray.md)
  max_retries: 3                 # runs of a task whose worker or node died, after the first
  object_store_mb: 256           # [MiB] object store of the head started for the study (results wait there)
ros:                             # the ROS-graph back end (`fly-g1 study --backend ros`)
  episode_timeout: 300.0         # [s] wall time for one episode (reset to its end), else the graph fails
  service_timeout: 60.0          # [s] per call of the study's client (step_simulation, probe), + 2 s per step
  recorder_node: recorder_node   # node name of `ros2 bag record`: sim_node sends step 0 once it has matched it
  settle: 0.5                    # [s] after the recorder has subscribed to every topic (and after the last episode)
  retries: 2                     # redo in a new graph a run whose episode came out incomplete (late match under load)

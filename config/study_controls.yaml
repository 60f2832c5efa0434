# The study's protocol for one student of the controls (config/controls.yaml): the student's 63 intact
# conditions, motor-state reset (h = 0 before every call) and the probes; no reference runs.
# A variant of study.yaml (base) that changes only what is listed here.
base: study
output: results/controls/study
runs:
  intact: [t_graph]

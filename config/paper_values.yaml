# The study's reported values, so that `fly-g1 report` can show them next to the reproduced ones.
# Source: the study "Humanoid Locomotion with a Fly-Inspired Recurrent Controller", its results.tex (the
# \newcommand macros and \ConditionRows). Columns of conditions: terrain, v (m/s), T_graph successes / 3,
# median Delta x (m), median E_v (m/s), R1 (reference) successes / 3.
source: "Humanoid Locomotion with a Fly-Inspired Recurrent Controller (results.tex: macros and \\ConditionRows)"
macros:
  GraphSuccess: 61          # intact T_graph successes / 63
  TeacherSuccess: 62        # reference (R1) successes / 63
  ResetSuccess: 0           # motor-state-reset successes / 21
  GraphNominalSuccess: 19   # intact T_graph successes at yaw 0 / 21
  ProbeCount: 252           # probe states
  GraphSteps: 37785         # intact T_graph policy calls over the 63 runs
  ResetFallMin: 1.14        # s
  ResetFallMax: 1.30        # s
  ResetFallMedian: 1.28     # s
  HVDeltaMedian: 2.436      # median Delta of zero_motor_state, probe states with step > 0
  HVDeltaMax: 4.965         # max Delta of zero_motor_state over all probes
  PropDeltaMedian: 1.507    # median Delta of zero_input
conditions:                 # [terrain, speed, t_graph successes, median dx, median E_v, reference successes]
  - [flat, 0.3, 3, 4.85, 0.139, 3]
  - [flat, 0.5, 3, 6.85, 0.120, 3]
  - [flat, 0.8, 3, 9.59, 0.125, 3]
  - [rough, 0.3, 3, 3.75, 0.102, 3]
  - [rough, 0.5, 3, 6.02, 0.119, 3]
  - [rough, 0.8, 2, 7.92, 0.271, 2]
  - [uphill, 0.3, 3, 3.64, 0.066, 3]
  - [uphill, 0.5, 3, 5.40, 0.089, 3]
  - [uphill, 0.8, 3, 8.30, 0.163, 3]
  - [downhill, 0.3, 3, 4.46, 0.120, 3]
  - [downhill, 0.5, 3, 6.09, 0.122, 3]
  - [downhill, 0.8, 3, 8.77, 0.196, 3]
  - [upstairs, 0.3, 2, 2.70, 0.132, 3]
  - [upstairs, 0.5, 3, 5.39, 0.142, 3]
  - [upstairs, 0.8, 3, 8.39, 0.184, 3]
  - [downstairs, 0.3, 3, 4.75, 0.160, 3]
  - [downstairs, 0.5, 3, 6.32, 0.160, 3]
  - [downstairs, 0.8, 3, 9.52, 0.176, 3]
  - [discrete_steps, 0.3, 3, 3.74, 0.103, 3]
  - [discrete_steps, 0.5, 3, 5.68, 0.167, 3]
  - [discrete_steps, 0.8, 3, 7.65, 0.206, 3]

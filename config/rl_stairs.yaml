# R1's stairs fine-tune: python -m fly_g1_policy.rl --config rl_stairs --init-from models/r1.onnx
# A variant of rl.yaml (base) that changes only what is listed here.
base: rl
iterations: 20000                # PPO iterations in all (the run counter continues the checkpoint's)
curriculum:                      # the base's success-rate levels per terrain type (mode: success)
  weights:                       # fixed terrain sampling weights: half of the episodes on stairs
    flat: 0.1
    rough: 0.1
    uphill: 0.1
    downhill: 0.05
    upstairs: 0.3
    downstairs: 0.2
    discrete_steps: 0.15
ppo:
  min_noise_std_joints:          # exploration floor on the sagittal leg joints (raw action units)
    hip_pitch: 0.12
    knee: 0.12
    ankle_pitch: 0.12
  value_warmup: 150              # iterations: an --init-from run starts a new critic; the actor waits
                                 # until it fits (a short warm-up lets a poor critic's advantages move it)

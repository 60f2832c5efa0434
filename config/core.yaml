# The T_graph controller ("ei_graph" core): sizes, parametrisation and initialisation.
# Equations: paper eqs. projection/core/readout, supplement eqs. upstream/descending/cell.
core_name: ei_graph

sizes:
  n_obs: 82               # p: body-and-command vector
  n_proj: 64              # u: input projection
  n_z: 128                # z: descending bottleneck
  n_beta: 256             # beta: upstream state
  depth_shape: [36, 32]   # d: normalised depth array (flattened row-major to 1152 inside the model)
  n_depth_features: 32    # E_d(d)
  n_actions: 15           # a: 12 leg + 3 waist raw actions
  n_actuators: 29         # body: 15 policy-controlled + 14 held joints

# Update coefficient alpha = lo + (hi - lo) * sigmoid(theta), per core entry.
alpha:
  lo: 0.1
  hi: 0.8
  init_lo: 0.15           # initial alpha drawn uniformly in [init_lo, init_hi]
  init_hi: 0.7

init:
  seed: 0
  # Recurrent magnitudes |W_ij| = gain * m_ij / sum_i m_ij (in-strength normalisation per target column),
  # m = transform(synapse count). Then every column has sum_i |W_ij| = gain < 1, so the core update is a
  # contraction in the max-norm with factor <= 1 - alpha_min (1 - gain): it cannot explode, and with a
  # positive drive it settles on a non-zero fixed point instead of dying out (Li et al. 2023: check the
  # initial recurrent gain).
  recurrent_gain: 0.9
  magnitude_transform: count      # count | log1p | sqrt
  projection_std: fan_in          # P ~ N(0, 1/210)
  input_std: fan_in               # B ~ N(0, 1/64)
  core_bias: 0.05                 # b: small positive drive so part of the core is active from zero input
  readout_std: fan_in             # C ~ N(0, 1/135)
  depth_encoder_std: fan_in       # E_d ~ N(0, 1/1152)
  gru_uniform: inv_sqrt_hidden    # GRU weights ~ U(-1/sqrt(256), 1/sqrt(256)) (torch GRUCell convention)
  descending_std: fan_in          # Q ~ N(0, 1/256)
  # Bias of the descending bottleneck z = ReLU(beta' Q^T + b_z). 0.0 = ordinary init; a negative value
  # (e.g. -3.0) starts z silent, as in the study's evaluated regime. Training decides either way.
  descending_bias: 0.0

# Recurrent-gain check: constant input for this many calls (600 = one 12 s episode at 50 Hz).
gain_check:
  n_calls: 600
  seed: 1
  p_std: 1.0

# float64 reference vs ONNX Runtime float32 over recorded inputs (paper "Provenance": 1.69e-6 / 1.22e-6).
numerical_check:
  n_calls: 20
  seed: 2
  p_std: 1.0
  tolerance: 1.0e-5

onnx:
  opset: 21
  ir_version: 10
  model_version: 1
  # Recurrence layout: ell (in-degree buckets of padded width ceil(growth^k), GatherElements + ReduceSum)
  # or scatter (GatherElements + ScatterElements add; simpler, ~0.25 ms slower per call).
  sparse_layout: ell
  ell_growth: 1.25


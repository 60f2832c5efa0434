# The recurrent core's connectome (paper: "Core organization and resource context"; methods.md).
# `source` picks the builder in fly_g1_policy/connectome.py:
#   synthetic    - seeded generator that reproduces every count the study reports for the deployed core
#   neuprint_csv - a real neuPrint-style export (neurons table + edge table), selected by the rules below
source: synthetic

# Entry order in every Connectome: classes in this order (DN, IN, MN), then by group, then by id.
class_order: [DN, IN, MN]

# What a row sign of 0 ("unspecified" annotation) means for the weights of that presynaptic row.
# excitatory: the row's weights are >= 0 (the annotation stays 0; only the Dale sign D is +1).
unsigned_rule: excitatory          # excitatory | inhibitory

synthetic:
  seed: 20260923
  # Per class: count, region label, sign annotation counts (pos + neg + unspecified = count),
  # visualisation groups (names are synthetic and carry the `syn_` prefix), soma placement (um-like units).
  # Totals: n = 3609 (1286 BRAIN + 2323 T1); signs +1979 / -1544 / 0: 86; 12 + 19 + 6 = 37 groups.
  classes:
    DN:
      count: 1286
      region: BRAIN
      signs: {pos: 780, neg: 466, unspecified: 40}
      # descending-type families (Namiki-style DNa/DNb/... prefixes)
      groups: [syn_DNa, syn_DNb, syn_DNc, syn_DNd, syn_DNg, syn_DNge, syn_DNp, syn_DNx, syn_DNxl,
               syn_DNml, syn_DNfl, syn_DNut]
      soma_center: [0.0, 0.0, 420.0]
      soma_spread: [180.0, 90.0, 60.0]      # spread of group centroids around the class centre
      group_spread: [35.0, 25.0, 20.0]      # spread of entries around their group centroid
      z_clip: [250.0, 620.0]                # brain entries always lie above every T1 entry
    IN:
      count: 2188
      region: T1
      signs: {pos: 1064, neg: 1078, unspecified: 46}
      # hemilineage-like names of the prothoracic (T1) neuromere
      groups: [syn_00A, syn_00B, syn_01A, syn_01B, syn_02A, syn_03A, syn_03B, syn_04B, syn_05B, syn_06A,
               syn_06B, syn_07B, syn_08A, syn_08B, syn_09A, syn_09B, syn_10B, syn_12A, syn_12B]
      soma_center: [0.0, 0.0, -120.0]
      soma_spread: [110.0, 60.0, 35.0]
      group_spread: [25.0, 20.0, 15.0]
      z_clip: [-260.0, 0.0]
    MN:
      count: 135
      region: T1
      signs: {pos: 135, neg: 0, unspecified: 0}   # fly motor neurons are cholinergic
      # leg-muscle targets of T1 motor pools
      groups: [syn_coxa_promotor_remotor, syn_trochanter_flexor, syn_trochanter_extensor,
               syn_tibia_flexor, syn_tibia_extensor, syn_tarsus_depressor_levator]
      soma_center: [0.0, 0.0, -150.0]
      soma_spread: [120.0, 50.0, 30.0]
      group_spread: [20.0, 15.0, 12.0]
      z_clip: [-260.0, 0.0]
  group_size:
    min: 12                 # every group has at least this many entries
    dirichlet: 2.0          # concentration of the group-size proportions (smaller = more uneven)
  # Exact non-zero counts N_ab per (source class -> target class) block; sum = 101,263 (0.777% of 3609^2).
  # DN->IN and IN->MN are the densest blocks; MN rows (motor outputs) are sparse.
  # Densities: DN>DN 0.54%, DN>IN 1.35%, DN>MN 2.02%, IN>DN 0.21%, IN>IN 0.75%, IN>MN 2.54%,
  #            MN>DN 0.06%, MN>IN 0.30%, MN>MN 1.44%.
  blocks:
    DN: {DN: 9000, IN: 38000, MN: 3500}
    IN: {DN: 6000, IN: 36000, MN: 7500}
    MN: {DN: 100, IN: 900, MN: 263}
  total_nnz: 101263
  # Exactly this many self-connections, drawn from signed rows of one class (counted inside its block).
  diagonal: {class: IN, count: 2}
  # The 86 unspecified-sign rows carry exactly this many non-zeros, split over blocks in proportion to
  # each block's expected share (largest-remainder rounding).
  unsigned_rows_nnz: 1452
  # Heavy-tailed degrees: log-normal out-/in-propensities per entry (sigma of log).
  out_propensity_sigma: 1.0
  in_propensity_sigma: 0.8
  # Spatial locality: pair score multiplied by exp(-distance / length) (um), per source class -> target class.
  locality_length:
    DN: {DN: 150.0, IN: 600.0, MN: 600.0}
    IN: {DN: 600.0, IN: 80.0, MN: 100.0}
    MN: {DN: 600.0, IN: 100.0, MN: 80.0}
  # Synapse-count-like magnitudes: count = threshold + floor(exp(N(mu, sigma))).
  weight: {threshold: 5, lognormal_mu: 1.2, lognormal_sigma: 1.1}

neuprint_csv:
  neurons_csv: null          # path to the neurons table (CSV); relative paths are taken from the repo root
  edges_csv: null            # path to the edge table (CSV)
  columns:                   # neurons-table column names
    id: bodyId
    class: superclass
    group: group
    x: somaX                 # or set `soma` to a single column holding "[x, y, z]"
    y: somaY
    z: somaZ
    soma: null
    neuromere: somaNeuromere
    sign: null               # optional explicit sign column (+1 / -1 / 0); wins over transmitter
    transmitter: consensusNt
  edge_columns: {pre: body_pre, post: body_post, weight: weight}
  # Superclass value -> core class. Rows of other superclasses are dropped.
  class_map: {descending_neuron: DN, vnc_intrinsic: IN, vnc_motor: MN}
  # Selection per class: neuromeres to keep (null = any) and the region label the entries get
  # (null = the neuromere value). The study's annotation file is `t1_w5`: T1 + threshold 5 (a reading).
  selection:
    DN: {neuromeres: null, region: BRAIN}
    IN: {neuromeres: [T1], region: null}
    MN: {neuromeres: [T1], region: null}
  weight_threshold: 5        # w5: keep an edge when its summed synapse weight >= this
  sum_duplicate_edges: true  # per-ROI adjacency rows are summed before thresholding
  transmitter_sign:          # lower-case transmitter -> sign; anything else -> 0 (unspecified)
    acetylcholine: 1
    gaba: -1
    glutamate: -1
  missing_group: unassigned  # group label used when the group cell is empty (prefixed with the class)

# Checkpoints used when none is given (paths relative to the checkout / installed share directory).
# t_graph.onnx: the distilled student (make train; provenance in models/t_graph.provenance.json).
# t_graph_init.onnx: the same core initialised and untrained (scripts/make_init_checkpoint.py).
t_graph: models/t_graph.onnx
# r1.onnx: the privileged reference trained by PPO (python -m fly_g1_policy.rl; provenance beside it).
r1: models/r1.onnx
# What the study's "reference" is: r1 (models/r1.onnx) or fastsac (the blind pretrained walker).
reference: r1

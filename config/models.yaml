# Checkpoints used when none is given (paths relative to the checkout / installed share directory).
# t_graph.onnx: the distilled student (make train; provenance in models/t_graph.provenance.json).
# t_graph_init.onnx: the same core initialised and untrained (scripts/make_init_checkpoint.py).
t_graph: models/t_graph.onnx

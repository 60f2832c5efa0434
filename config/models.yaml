# Checkpoints used when none is given (paths relative to the checkout / installed share directory).
# Until the trained checkpoint lands (training issue) t_graph is the initialised, untrained core.
t_graph: models/t_graph_init.onnx

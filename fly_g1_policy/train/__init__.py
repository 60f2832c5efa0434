"""Distillation of the T_graph core from a reference walker (DAgger + truncated BPTT), on CPU.

Folders follow the loop: ``settings`` (config), ``rollout`` (worker processes: the shared headless simulator,
observation builder and action map; student NumPy core acts, teacher labels; ``ray_rollout``: the same tasks
on Ray, ``--executor ray``), ``learner`` (torch module,
masked MSE, truncated BPTT, Dale/support/alpha constraints kept exact), ``state`` (resumable checkpoints),
``curves`` (CSV logs and the PNG plot), ``run`` (the iteration loop and the ONNX export).
Entry point: ``python -m fly_g1_policy.train --help`` (also ``fly-g1 train``).
"""

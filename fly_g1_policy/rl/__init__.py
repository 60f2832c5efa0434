"""PPO training of the privileged reference R1 on the terrain curriculum (issue 8).

Folders follow the loop: :mod:`~fly_g1_policy.rl.env` (the shared simulator, terrains and termination at
the training timestep), :mod:`~fly_g1_policy.rl.rewards` (named reward terms),
:mod:`~fly_g1_policy.rl.curriculum` (terrain levels), :mod:`~fly_g1_policy.rl.workers` (rollout processes),
:mod:`~fly_g1_policy.rl.ray_workers` (the same workers as Ray actors, ``--executor ray``),
:mod:`~fly_g1_policy.rl.networks` (actor warm-started from the pretrained walker, critic, ONNX export),
:mod:`~fly_g1_policy.rl.ppo` (GAE and the clipped PPO update), :mod:`~fly_g1_policy.rl.run` (the resumable
loop). ``python -m fly_g1_policy.rl --help``.
"""

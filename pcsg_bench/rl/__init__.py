"""The RL track: ``PCSGUrban-v0`` for stable-baselines3 (``docs/rl.md``).

* :class:`~pcsg_bench.rl.wrappers.RLWrapper` / :func:`~pcsg_bench.rl.wrappers.make_rl_env`:
  channel-first uint8 images + one vector in, ``[steer, accel]`` out
  (:class:`~pcsg_bench.rl.env_config.RLEnvConfig`);
* :class:`~pcsg_bench.rl.features.UrbanFeaturesExtractor`: the SB3 features extractor;
* :func:`~pcsg_bench.rl.training.train_rl`: ``pcsg-bench rl train`` (PPO, SAC);
* :class:`~pcsg_bench.rl.agent.SB3Agent`: ``--agent sb3 --checkpoint RUN/model.zip``.

Import the submodules: this package imports nothing heavy by itself.
"""

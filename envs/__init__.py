"""The simulated urban world and the Gymnasium environment (import name ``pcsg_bench.envs``)."""

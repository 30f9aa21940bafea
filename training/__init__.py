"""Training learned chainenv policies with stable-baselines3 (the `train` extra): a shared-policy VecEnv adapter and
the PPO script (`python -m training.train_ppo --help`)."""

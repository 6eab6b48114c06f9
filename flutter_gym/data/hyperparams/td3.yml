# RL Zoo format (rl_zoo3.train --conf-file); also read by `flutter-gym train --algo td3`.
PanelFlutterPullUp-v0:
  n_envs: 8
  n_timesteps: !!float 3e5
  # same training-time shaping as ppo.yml (flutter_gym/training/wrappers.py)
  env_wrapper:
    - flutter_gym.training.wrappers.SmallCycleBonusWrapper:
        bonus: 30.0
        per_step: 0.5
        window: 1.0
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 1e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.995
  train_freq: 8
  gradient_steps: 4
  noise_type: 'normal'
  noise_std: 0.2
  policy_kwargs: "dict(net_arch=[256, 256])"

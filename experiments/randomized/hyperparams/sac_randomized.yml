# RL Zoo format; also read by `flutter-gym train --algo sac --hyperparams experiments/randomized/hyperparams/sac_randomized.yml`.
# The randomized task (hidden flight condition, noisy sensors); no shaping, no demonstrator.
PanelFlutterPullUpRandomized-v1:
  n_envs: 8
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 3e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.995
  tau: 0.01
  train_freq: 4
  gradient_steps: 4
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256])"

# RL Zoo format; also read by `flutter-gym train --algo ppo --hyperparams experiments/randomized/hyperparams/ppo_randomized.yml`.
# The randomized task (hidden flight condition, noisy sensors); no shaping, no demonstrator.
PanelFlutterPullUpRandomized-v1:
  n_envs: 32
  n_timesteps: !!float 4e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  ent_coef: 0.0
  clip_range: 0.2
  max_grad_norm: 0.5
  vf_coef: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-0.5)"

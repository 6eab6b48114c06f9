# flutter-gym train only (action_values is not an RL Zoo key):
#   flutter-gym train --algo ppo --seed 0 --hyperparams agents/hyperparams/ppo_randomized_discrete.yml
# The randomized task (hidden flight condition, noisy sensors), no shaping, no demonstrator:
# a categorical head over nine load-factor commands and the last 4 observations (memory of the
# hidden context).
PanelFlutterPullUpRandomized-v0:
  n_envs: 32
  n_timesteps: !!float 4e5
  frame_stack: 4
  # n = 1, 1.5, 2, 2.5, 3, 3.5, 4, 5, 6 with the default bounds [1, 6]
  action_values: [-1.0, -0.8, -0.6, -0.4, -0.2, 0.0, 0.2, 0.6, 1.0]
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.01
  clip_range: 0.2
  max_grad_norm: 0.5
  vf_coef: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]))"

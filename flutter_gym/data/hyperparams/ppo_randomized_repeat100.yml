# flutter-gym train only (action_repeat is not an RL Zoo key):
#   flutter-gym train --algo ppo --seed 0 --hyperparams ppo_randomized_repeat100 --eval-freq 3000 --eval-episodes 32
# The randomized task, no shaping, no demonstrator; a decision every 100 control steps (10 tau):
# two decisions in the maneuver window. Timesteps count decisions (100 env steps each).
PanelFlutterPullUpRandomized-v0:
  n_envs: 32
  n_timesteps: !!float 6e4
  action_repeat: 100
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 24
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  max_grad_norm: 0.5
  vf_coef: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.0)"

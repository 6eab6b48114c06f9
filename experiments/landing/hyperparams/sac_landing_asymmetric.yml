# flutter-gym train only (action_repeat is not an RL Zoo key):
#   flutter-gym train --algo sac --seed 0 --hyperparams experiments/landing/hyperparams/sac_landing_asymmetric.yml --out runs/landing_sac --eval-freq 25000 --eval-episodes 32
# RL alone on the landing task: SAC on the task's own reward (limit-cycle character term
# included), no shaping, no demonstrator. A decision every 5 control steps (0.5 tau), the last
# 8 decisions' observations stacked (4 tau of sensors). Asymmetric actor-critic:
# context_in_obs appends the hidden lam for the critics only; the actor
# (flutter_gym.training.policies, frames=8) reads the noisy sensors alone.
PanelFlutterPullUpLanding-v0:
  env_kwargs:
    context_in_obs: true
  n_envs: 8
  n_timesteps: !!float 1e6
  action_repeat: 5
  frame_stack: 8
  policy: 'HiddenContextMlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.99
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256], frames=8)"

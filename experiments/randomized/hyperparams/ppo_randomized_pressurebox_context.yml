# flutter-gym train only (action_repeat is not an RL Zoo key):
#   flutter-gym train --algo ppo --seed 0 --hyperparams experiments/randomized/hyperparams/ppo_randomized_pressurebox_context.yml --eval-freq 20000 --eval-episodes 32
# PPO, a decision every 10 control steps, on a pressure-loaded context box (lam 140-230,
# Rx/pi^2 -3.6 .. -1.5, P 0-40): a task variant.
# The context is in the observation: a diagnostic, not a policy of the task.
PanelFlutterPullUpRandomized-v1:
  env_kwargs:
    lam_range: [140, 230]
    rx_over_pi2_range: [-3.6, -1.5]
    pressure_range: [0, 40]
    context_in_obs: true
  n_envs: 32
  n_timesteps: !!float 3e5
  action_repeat: 10
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 64
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  max_grad_norm: 0.5
  vf_coef: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.0)"

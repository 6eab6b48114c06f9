# flutter-gym train only (action_repeat is not an RL Zoo key):
#   flutter-gym train --algo sac --seed 0 --hyperparams experiments/randomized/hyperparams/sac_randomized_pressurebox_asymmetric.yml --eval-freq 5000 --eval-episodes 32
# SAC, a decision every 10 control steps (timesteps count decisions), on a pressure-loaded
# context box (lam 140-230, Rx/pi^2 -3.6 .. -1.5, P 0-40): a task variant.
# The context is in the observation for the critics only: the actor (flutter_gym.training.policies)
# never sees it, so it is a policy of the task; asymmetric actor-critic.
PanelFlutterPullUpRandomized-v1:
  env_kwargs:
    lam_range: [140, 230]
    rx_over_pi2_range: [-3.6, -1.5]
    pressure_range: [0, 40]
    context_in_obs: true
  n_envs: 8
  n_timesteps: !!float 1.5e5
  action_repeat: 10
  policy: 'HiddenContextMlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.97
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256])"

# flutter-gym train only (action_values is not an RL Zoo key):
#   flutter-gym train --algo ppo --seed 0 --hyperparams experiments/nominal/hyperparams/ppo_discrete.yml
# ppo.yml (small-cycle shaping) with the categorical head of ppo_expert.yml and no demonstrator:
# does pure RL find the phase timing once the commands are exact?
PanelFlutterPullUp-v0:
  n_envs: 32
  n_timesteps: !!float 1.5e6
  action_values: [-1.0, -0.6]      # n = 1 and n = 2 with the default bounds [1, 6]
  env_wrapper:
    - flutter_gym.training.wrappers.SmallCycleBonusWrapper:
        bonus: 30.0
        per_step: 0.5
        window: 1.0
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.01
  clip_range: 0.2
  max_grad_norm: 0.5
  vf_coef: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]))"

# RL Zoo format; also read by `flutter-gym train --algo ppo --hyperparams experiments/nominal/hyperparams/ppo_strong_shaping.yml`.
# ppo.yml with four times the per-step shaping and a larger end bonus (+2.0 per step, +100).
# One episode = 300 control steps (20 tau maneuver + 10 tau coast, 0.1 tau each).
PanelFlutterPullUp-v0:
  n_envs: 32
  n_timesteps: !!float 1.5e6
  env_wrapper:
    - flutter_gym.training.wrappers.SmallCycleBonusWrapper:
        bonus: 100.0
        per_step: 2.0
        window: 1.0
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  max_grad_norm: 0.5
  vf_coef: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-0.5)"

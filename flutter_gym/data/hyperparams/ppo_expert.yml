# flutter-gym train only (the keys action_values / expert / behaviour_cloning are not RL Zoo's):
#   flutter-gym train --algo ppo --seed 0 --hyperparams ppo_expert --ship ppo_phase_timed
# PPO with a categorical head over two exact commands (level flight, n = 2), initialised by
# behaviour cloning + DAgger of the phase-timing demonstrator (flutter_gym/controllers/phase_timed.py),
# then trained on by PPO on the default reward (no shaping). The evaluation task is the default env.
PanelFlutterPullUp-v0:
  n_envs: 32
  n_timesteps: !!float 3e5
  action_values: [-1.0, -0.6]      # n = 1 and n = 2 with the default bounds [1, 6]
  expert:
    phase_timed:
      n_peak: 2.0
      impulse_factor: 1.05
      margin: 3
  behaviour_cloning:
    episodes: 256
    dagger_rounds: 2
    epochs: 20
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 128
  batch_size: 512
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-5
  ent_coef: 0.0
  clip_range: 0.1
  max_grad_norm: 0.5
  vf_coef: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]))"

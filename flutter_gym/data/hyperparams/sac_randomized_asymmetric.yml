# flutter-gym train only (action_repeat is not an RL Zoo key):
#   flutter-gym train --algo sac --seed 0 --hyperparams sac_randomized_asymmetric --eval-freq 5000 --eval-episodes 32
# SAC on the randomized task, a decision every 10 control steps (1 tau; timesteps count
# decisions), the last 8 decisions' observations stacked (memory: the offset of a limit
# cycle, which shows the hidden pressure load, needs more than one snapshot).
# Asymmetric actor-critic: context_in_obs appends the flight condition for the critics only;
# the actor (flutter_gym.training.policies, frames=8) never sees it in any frame, so the
# policy that acts reads the noisy sensors alone. No shaping, no demonstrator.
PanelFlutterPullUpRandomized-v1:
  env_kwargs:
    context_in_obs: true
  n_envs: 8
  n_timesteps: !!float 1.5e5
  action_repeat: 10
  frame_stack: 8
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
  policy_kwargs: "dict(net_arch=[256, 256], frames=8)"

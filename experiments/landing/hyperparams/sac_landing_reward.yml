# flutter-gym train only (action_repeat is not an RL Zoo key):
#   flutter-gym train --algo sac --seed 0 --hyperparams experiments/landing/hyperparams/sac_landing_reward.yml --out runs/landing_sac_reward --eval-freq 25000 --eval-episodes 32
# RL alone on the landing task, trained on a landing-only reward: as sac_landing_asymmetric.yml
# (asymmetric critic, 8 stacked decisions of the noisy sensors, a decision every 0.5 tau), but
# the per-step deflection, chaos and effort terms are switched off and the limit-cycle term is
# doubled, so the training return is the landing bonus minus the turn and termination penalties.
# It is a training reward: the test rows fly the task's own reward (experiments/landing/learned.py).
PanelFlutterPullUpLanding-v0:
  env_kwargs:
    context_in_obs: true
    w_deflection: 0.0
    w_chaos: 0.0
    w_effort: 0.0
    w_limit_cycle: 100.0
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

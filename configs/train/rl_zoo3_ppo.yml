# rl-zoo3 hyperparameters for the gallery envs, matching configs/train/ppo_scratch.toml (PPO alone;
# rl-zoo3 has no imitation phase, which the default run starts with):
#   python -m rl_zoo3.train --algo ppo --env vl_gym/Gallery-v0 --gym-packages vl_gym \
#       -conf configs/train/rl_zoo3_ppo.yml
vl_gym/Gallery-v0: &gallery
  n_envs: 32
  n_timesteps: !!float 3e6
  env_kwargs:
    gallery: {kind: random, difficulty: 0.25, difficulty_max: 1.0}
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  n_steps: 128
  batch_size: 1024
  n_epochs: 5
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128])"

vl_gym/Gallery3Link-v0:
  <<: *gallery

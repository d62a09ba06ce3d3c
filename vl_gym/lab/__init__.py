"""What is built on the gallery env, through its public API only: the library code of the
``vl-gym`` sub-commands.

- :mod:`.train_config`: the training config (schema, loading, checks naming the key);
  :mod:`.train_envs`: a run's envs and the timer of their steps; :mod:`.seeds`: their seeds,
  independent streams per run seed and purpose; :mod:`.train`: the training run;
  :mod:`.imitation` (DAgger from CentreLinePlanner) and :mod:`.curriculum` (a difficulty
  curriculum), which a run switches on.
- :mod:`.evaluate`: a policy against the analytic planners; :mod:`.robustness`: the same under
  faults; :mod:`.sweep`: trains and evaluates a grid on Ray Tune.
- :mod:`.bench`: throughput; :mod:`.plots`: the figures.

Each module imports torch, stable-baselines3 and Ray only when a function needs them.
"""

name: optuna
best_params:
  controller.alpha: 0.8498942334028381
  controller.dt: 0.03
  controller.elite_fraction: 0.016948308633128385
  controller.horizon: 18
  controller.min_std: 2.0516506865783746
  noise.std: 3.953522638434062
best_value: 0.98924

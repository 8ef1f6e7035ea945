name: optuna
best_params:
  controller.dt: 0.03
  controller.horizon: 16
  controller.interpolation: hold
  noise.std: 0.4892305001557142
best_value: 0.98836

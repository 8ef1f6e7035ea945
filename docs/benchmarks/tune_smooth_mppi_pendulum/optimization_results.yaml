name: optuna
best_params:
  controller.horizon: 10
  controller.lambda_: 0.013704506978383848
  controller.rate_cost: 1.2445878092069258e-05
  noise.std: 0.2796564409385743
best_value: 0.98136

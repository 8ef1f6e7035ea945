name: optuna
best_params:
  controller.horizon: 10
  controller.lambda_: 0.04397626308093932
  controller.rate_cost: 8.575257888124225e-06
  noise.std: 1.2085482924459157
best_value: 0.98444

name: optuna
best_params:
  controller.horizon: 10
  controller.lambda_: 0.28343123649510915
  controller.rate_cost: 0.0009619394100734755
  noise.gain: 0.27105201770959764
best_value: 0.9450199340843215

name: optuna
best_params:
  controller.alpha: 0.3738481573965382
  controller.elite_fraction: 0.01482509038622833
  controller.horizon: 35
  controller.min_std: 0.026155537852276194
  noise.gain: 1.9631930367813697
best_value: 0.9684

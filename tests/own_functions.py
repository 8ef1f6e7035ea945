"""One's own plain functions, named by import path in the app's tests (``cost=function cost.running=...``): this
folder is on ``sys.path`` while the tests run (conftest.py), as a user's package would be installed."""

import torch


def pendulum_upright(x, u):
    """q(x, u): zero upright at rest (the pendulum's angle is 0 hanging), a little control."""
    return (1 + torch.cos(x[..., 0])) ** 2 + 0.01 * x[..., 1] ** 2 + 1e-3 * u[..., 0] ** 2


def pendulum_terminal(x):
    """phi(x): ten times the running cost's angle term at the horizon's end."""
    return 10.0 * (1 + torch.cos(x[..., 0])) ** 2


def wrong_shape(x, u):
    """Returns the state itself, (..., nx): not a cost's shape."""
    return x


def raises(x, u):
    raise RuntimeError("a cost that cannot be evaluated")


NOT_CALLABLE = 3.0

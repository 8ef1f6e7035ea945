"""The first example of docs/models.md runs as written and swings the pendulum up."""

import re
from pathlib import Path

import torch


def test_the_plain_function_example_runs_and_swings_up(capsys):
    text = (Path(__file__).parents[1] / "docs" / "models.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert len([line for line in code.splitlines() if line.strip()]) < 15
    torch.manual_seed(0)
    exec(compile(code, "docs/models.md", "exec"), {})
    printed = capsys.readouterr().out
    assert float(printed.split(":")[-1]) < -0.95  # cos(theta) near -1: upright

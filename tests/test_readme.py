"""The README's Python example runs as printed, so that it cannot drift from the API."""

import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_example_runs_and_means_what_it_says():
    text = (ROOT / "README.md").read_text()
    example = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    names: dict = {}
    exec(compile(example, "README.md", "exec"), names)  # noqa: S102 - the project's own example
    model, p = names["model"], names["p"]
    assert names["x1"].shape == (12,) and names["X"].shape == (101, 12)
    np.testing.assert_allclose(names["xdot"], 0, atol=1e-12)  # hover: at rest
    A, B = names["A"], names["B"]
    np.testing.assert_array_equal(A, model.A(names["x"], model.hover_input(p), p))
    np.testing.assert_array_equal(B, model.B(names["x"], model.hover_input(p), p))
    np.testing.assert_allclose(names["u"], model.hover_input(p), rtol=1e-12)  # the mixer undoes W⁻¹

"""The README's library example runs as printed and does what its comments say."""

from pathlib import Path

import torch

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_library_example_runs_as_printed():
    text = README.read_text()
    start = text.index("```python\nimport torch\nfrom geodesic_transfer.robot import load_robot")
    code = text[start + len("```python\n") : text.index("```\n", start + 10)]
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)  # noqa: S102 - our own documentation
    assert scope["M"].shape == (4, 8, 8) and set(scope["poses"]) >= {"hand_fixed_r1"}
    solution = scope["solution"]  # the continuation from the M geodesic
    assert bool(solution.success.all()) and all(float(v.min()) > 0 for v in solution.min_clearance.values())
    assert scope["m_path"].shape == (1, 6, 8) and solution.energy.dtype == torch.float64

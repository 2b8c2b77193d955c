"""The README's library example is ``examples/library.py`` as it is (tests/test_public_api.py runs it)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_prints_the_library_example_as_it_is():
    text = (ROOT / "README.md").read_text()
    start = text.index("```python\n") + len("```python\n")
    block = text[start : text.index("```\n", start)]
    example = (ROOT / "examples" / "library.py").read_text()
    assert block == example.split('"""', 2)[2].lstrip("\n")

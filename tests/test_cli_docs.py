"""docs/cli.md is the parser's own reference: regenerate it with
``python scripts/cli_docs.py > docs/cli.md`` when a command or option changes."""

import importlib.util
from pathlib import Path

from geodesic_transfer.cli import build_parser
from geodesic_transfer.pipeline.batch import EXIT_SOME_FAILED

ROOT = Path(__file__).resolve().parents[1]


def _generator():
    spec = importlib.util.spec_from_file_location("cli_docs", ROOT / "scripts" / "cli_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_docs_cli_md_is_generated_from_the_parser():
    generated = _generator().generate()
    assert (ROOT / "docs" / "cli.md").read_text() == generated, (
        "docs/cli.md is stale: run `python scripts/cli_docs.py > docs/cli.md`"
    )


def test_every_command_option_and_exit_code_is_documented():
    docs = _generator()
    text = (ROOT / "docs" / "cli.md").read_text()
    commands, _ = docs._commands(build_parser())
    assert set(docs.OUTPUTS) == set(commands)
    for name, sub in commands.items():
        assert f"### {name}\n" in text
        for action in sub._actions:
            for option in set(action.option_strings) - {"-h", "--help"}:  # in the global options
                assert f"`{option}`" in text, (name, option)
    assert "| `-h`, `--help` |" in text
    assert docs.EXIT_SOME_FAILED == EXIT_SOME_FAILED
    assert [code for code, _ in docs.EXIT_CODES] == [0, 1, 2, 3, 4, 130]

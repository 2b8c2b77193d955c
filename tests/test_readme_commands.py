"""The README's command blocks: the ones that need no download run as printed (in a fresh
directory, with the installed ``geodesic-transfer``); every other ``geodesic-transfer`` line
parses with the command line's own parser. The set-up block is what CI itself runs."""

import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from geodesic_transfer.cli import build_parser

README = Path(__file__).resolve().parents[1] / "README.md"
CLI = Path(sys.executable).parent / "geodesic-transfer"


def bash_blocks() -> list[str]:
    text, blocks, start = README.read_text(), [], 0
    while (start := text.find("```bash\n", start)) >= 0:
        end = text.index("```\n", start + 8)
        blocks.append(text[start + 8 : end])
        start = end
    return blocks


def commands(block: str) -> list[list[str]]:
    """The ``geodesic-transfer`` command lines of a block as argument lists (comments cut)."""
    lines = [shlex.split(line, comments=True) for line in block.splitlines()]
    return [words[1:] for words in lines if words and words[0] == "geodesic-transfer"]


def needs_no_download(block: str) -> bool:
    return "synthetic_reach.xml" in block


def test_the_readme_has_a_runnable_block_and_the_set_up_commands():
    blocks = bash_blocks()
    assert sum(needs_no_download(b) for b in blocks) == 1
    assert "bash scripts/install.sh && .venv/bin/python -m pytest -q" in blocks[0]


def test_every_readme_command_parses():
    parser = build_parser()
    lines = [c for block in bash_blocks() for c in commands(block)]
    assert len(lines) >= 10
    for words in lines:
        parser.parse_args(words)  # argparse exits (SystemExit) on a bad command line


@pytest.mark.slow
def test_the_quick_start_runs_as_printed(tmp_path):
    (block,) = [b for b in bash_blocks() if needs_no_download(b)]
    env = {k: v for k, v in os.environ.items() if k != "GEODESIC_TRANSFER_DATA"}  # no download
    for words in commands(block):
        done = subprocess.run(
            [str(CLI), "-q", *words], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
        )
        assert done.returncode == 0, f"{shlex.join(words)}: exit {done.returncode}\n{done.stderr[-2000:]}"
    assert (tmp_path / "runs" / "table" / "trajectory_inv_executable.npz").is_file()
    assert (tmp_path / "my-configs" / "table.yaml").is_file()

"""--timing reaches the config of experiment and transfer; retime refuses what is not a run."""

import pytest

from geodesic_transfer.cli import main
from geodesic_transfer.errors import EXIT_BAD_INPUT
from geodesic_transfer.resources import CONFIG_DIR, SYNTHETIC_CLIP

SYNTHETIC = str(SYNTHETIC_CLIP)


class Solved(Exception):
    pass


@pytest.fixture
def timing_seen(monkeypatch):
    seen = []

    def solving(config, **kwargs):
        seen.append(config.timing)
        raise Solved  # enough: the config reached the solver

    monkeypatch.setattr("geodesic_transfer.pipeline.experiment.run_experiment", solving)
    return seen


@pytest.mark.parametrize(("given", "expected"), [([], "both"), (["--timing", "limits"], "limits")])
def test_timing_option_of_experiment(tmp_path, timing_seen, given, expected):
    with pytest.raises(Solved):
        main(["--quiet", "experiment", str(CONFIG_DIR / "table.yaml"), "--out", str(tmp_path / "o"), *given])
    assert timing_seen == [expected]


def test_timing_option_of_transfer(tmp_path, timing_seen):
    with pytest.raises(Solved):
        main(["--quiet", "transfer", SYNTHETIC, "--out", str(tmp_path / "o"), "--timing", "human"])
    assert timing_seen == ["human"]


def test_timing_option_refuses_other_values(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["experiment", str(CONFIG_DIR / "table.yaml"), "--out", str(tmp_path), "--timing", "fast"])
    assert exit_info.value.code == 2 and "invalid choice: 'fast'" in capsys.readouterr().err


def test_retime_needs_a_run_directory(tmp_path, capsys):
    assert main(["retime", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "holds no config.yaml: give the output directory of a run" in capsys.readouterr().err

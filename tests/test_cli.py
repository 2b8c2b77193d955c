"""The command line's own behaviour: --version, global options after the command, parsing
without torch, --set overrides checked by the strict loader, the shipped configs by name,
and the messages that point a config to the command it belongs to."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

import geodesic_transfer
from geodesic_transfer.cli import build_parser, main
from geodesic_transfer.config.transfer import arm_configs
from geodesic_transfer.errors import EXIT_BAD_INPUT, EXIT_OK
from geodesic_transfer.resources import CONFIG_DIR, SYNTHETIC_CLIP, shipped_config, shipped_configs

SYNTHETIC = str(SYNTHETIC_CLIP)


def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"geodesic-transfer {geodesic_transfer.__version__}\n"


@pytest.mark.parametrize("argv", [["-q", "configs"], ["configs", "-q"], ["configs", "--quiet"]])
def test_quiet_before_or_after_the_command(argv):
    assert build_parser().parse_args(argv).quiet is True


def test_quiet_defaults_to_false_on_every_command():
    assert build_parser().parse_args(["configs"]).quiet is False
    assert build_parser().parse_args(["transfer", "m.xml", "--out", "o"]).quiet is False


def test_parsing_and_help_do_not_import_torch():
    code = (
        "import sys\n"
        "from geodesic_transfer.cli import build_parser\n"
        "build_parser().parse_args(['transfer', 'm.xml', '--out', 'o', '--set', 'solver.starts=4'])\n"
        "try:\n"
        "    build_parser().parse_args(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(sorted(m for m in ('torch', 'numpy', 'rerun') if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.splitlines()[-1] == "[]"


def test_configs_lists_and_copies_the_shipped_ones(tmp_path, capsys):
    assert main(["configs"]) == EXIT_OK
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == list(shipped_configs())
    assert any(line.split()[:2] == ["table", "scene"] for line in out)
    assert any(line.split()[:2] == ["transfer", "transfer"] for line in out)
    assert main(["configs", "--copy", str(tmp_path / "mine")]) == EXIT_OK
    copied = sorted(p.name for p in (tmp_path / "mine").iterdir())
    assert copied == sorted(p.name for p in CONFIG_DIR.glob("*.yaml"))
    assert f"copied {len(copied)} configs to {tmp_path / 'mine'}" in capsys.readouterr().out
    assert main(["configs", "--copy", str(tmp_path / "mine")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"error: configs --copy: {tmp_path / 'mine'} already holds arms_crossing.yaml, " in err
    assert "; pass --overwrite to replace them or choose another directory." in err
    assert main(["-q", "configs", "--copy", str(tmp_path / "mine"), "--overwrite"]) == EXIT_OK
    assert capsys.readouterr().out == ""


def _captured_experiment(monkeypatch) -> dict:
    seen = {}

    def run(config, out, args):
        seen["config"] = config
        return EXIT_OK

    monkeypatch.setattr("geodesic_transfer.cli._run_config", run)
    return seen


def test_a_shipped_config_runs_by_name_and_a_path_by_its_file(tmp_path, monkeypatch, capsys):
    seen = _captured_experiment(monkeypatch)
    for given in ("table", "table.yaml", str(shipped_config("table"))):
        assert main(["experiment", given, "--out", str(tmp_path / "o")]) == EXIT_OK
        assert seen.pop("config").name == "table"
    raw = yaml.safe_load(shipped_config("table").read_text())
    (tmp_path / "table.yaml").write_text(yaml.safe_dump(dict(raw, name="mine"), sort_keys=False))
    monkeypatch.chdir(tmp_path)
    assert main(["experiment", "table.yaml", "--out", "o"]) == EXIT_OK  # the file here comes first
    assert seen.pop("config").name == "mine"
    assert main(["experiment", "nope", "--out", "o"]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err == (
        "error: config file 'nope' does not exist (`geodesic-transfer configs` lists the shipped ones, "
        "which run by name).\n"
    )


def test_set_overrides_config_fields(tmp_path, monkeypatch):
    seen = _captured_experiment(monkeypatch)
    sets = ["--set", "solver.starts=4", "--set", "variants.inv.sigma=0.1", "--set", "evaluation.mesh_check=false"]
    assert main(["experiment", "table", "--out", str(tmp_path), *sets, "--timing", "human"]) == EXIT_OK
    config = seen["config"]
    assert config.solver.starts == 4 and config.variants["inv"].sigma == 0.1
    assert config.evaluation.mesh_check is False and config.timing == "human"
    assert config.variants["exp"].sigma == 1.0  # the rest as the file says


def test_set_reaches_transfer_batch_and_reproduce(tmp_path, monkeypatch):
    seen = {}
    monkeypatch.setattr(
        "geodesic_transfer.pipeline.transfer.run_transfer", lambda base, arm, out, options: seen.update(base=base)
    )
    monkeypatch.setattr("geodesic_transfer.cli._report_runs", lambda outcome, args: EXIT_OK)
    argv = ["transfer", SYNTHETIC, "--out", str(tmp_path / "t"), "--set", "solver.starts=3"]
    assert main([*argv, "--set", "variants.inv.d0=0.3"]) == EXIT_OK
    config = arm_configs(seen["base"], "right")[""]
    assert config.solver.starts == 3 and config.variants["inv"].d0 == 0.3

    from geodesic_transfer.pipeline.batch import BatchOptions, plan
    from geodesic_transfer.pipeline.batch_inputs import collect_items

    jobs = plan(collect_items([SYNTHETIC]), BatchOptions(out=tmp_path / "b", overrides=("solver.starts=2",)))
    assert jobs[0].base["solver"]["starts"] == 2

    def run_many(configs, out, **kwargs):
        seen["configs"] = configs
        return EXIT_OK

    monkeypatch.setattr("geodesic_transfer.pipeline.reproduce.run_many", run_many)
    assert main(["reproduce", "--only", "table", "--out", str(tmp_path / "r"), "--set", "solver.starts=5"]) == 0
    assert seen["configs"]["table"].solver.starts == 5


@pytest.mark.parametrize(
    "given, message",
    [
        (
            "solver.startz=4",
            "solver: unknown key(s) startz; allowed keys are: num_control_points, num_samples, max_iterations, "
            "refinements, starts.",
        ),
        ("solver.starts=four", "solver.starts: expected an integer, got 'four'."),
        ("variants.inv.sigma=high", "variants.inv.sigma: expected a number, got 'high'."),
        (
            "variants.inv.sigmaa=0.1",
            "variants.inv: unknown key(s) sigmaa; allowed keys are: metric, barrier, sigma, lam, n, d0, form, "
            "direction, damping, scale, aggregation, temperature, joint_limits, self_collision, obstacles, "
            "initial_guess, weights.",
        ),
        ("name.x=1", "--set name.x: name is 'table' in the config, not a mapping with fields."),
        (
            "starts",
            "--set 'starts': give KEY=VALUE with KEY a config field's YAML path, e.g. --set solver.starts=4 or "
            "--set variants.inv.sigma=0.1.",
        ),
        (
            "solver.starts=[1,2",
            "--set solver.starts: the value '[1,2' is not valid YAML (expected ',' or ']', but got '<stream end>').",
        ),
    ],
)
def test_set_refuses_a_wrong_key_or_type_with_its_yaml_path(given, message, tmp_path, capsys):
    assert main(["-q", "experiment", "table", "--out", str(tmp_path / "o"), "--set", given]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err == f"error: {message}\n"
    assert not (tmp_path / "o").exists()


def test_each_config_kind_points_to_its_command(tmp_path, capsys):
    assert main(["transfer", SYNTHETIC, "--config", "table", "--out", str(tmp_path / "t")]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err == (
        "error: table: this config is a scene/experiment config (one geodesic from scene.start to scene.goal), "
        "not a transfer config; run it with `geodesic-transfer experiment table`.\n"
    )
    assert main(["experiment", "transfer", "--out", str(tmp_path / "e")]) == EXIT_BAD_INPUT
    assert capsys.readouterr().err == (
        "error: transfer: this is a transfer config (its scene.motion.file is empty: `transfer` sets it from its "
        "MOTION argument), not an experiment config; use `geodesic-transfer transfer MOTION.xml --config "
        "transfer`.\n"
    )


def test_a_joint_exactly_at_its_lower_limit_is_within_the_limits(tmp_path, capsys):
    """The start may sit on a limit (inclusive bounds); only beyond it is refused."""
    from geodesic_transfer.robot import load_robot

    arm = load_robot("armar6", "right")
    raw = yaml.safe_load(shipped_config("table").read_text())
    raw["variants"] = {"kinetic": {"metric": "kinetic"}}
    raw["paper"] = {}
    raw["evaluation"] = {"mesh_check": False}
    raw["scene"]["start"]["joints"][4] = float(arm.lower[4])  # arm_t56's lower limit, 0
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    argv = ["-q", "experiment", str(tmp_path / "c.yaml"), "--no-record", "--set", "solver.max_iterations=5"]
    assert main([*argv, "--out", str(tmp_path / "at")]) == EXIT_OK
    raw["scene"]["start"]["joints"][4] = -1e-9
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    assert main([*argv, "--out", str(tmp_path / "beyond")]) == EXIT_BAD_INPUT
    assert "error: scene.start: joint 'arm_t56_joint_r1' = -1e-09 is outside its limits [0, " in capsys.readouterr().err

"""`batch` inputs: files, directories, plain lists and YAML manifests with per-motion
overrides; each motion's hash; the manifest's last line per motion. No Ray here."""

import json
import shutil
from pathlib import Path

import pytest

from geodesic_transfer.errors import EXIT_BAD_INPUT, ConfigFileError
from geodesic_transfer.pipeline.batch import BatchOptions, plan, read_manifest
from geodesic_transfer.pipeline.batch_inputs import BatchItem, collect_items
from geodesic_transfer.resources import SYNTHETIC_CLIP

SYNTHETIC = str(SYNTHETIC_CLIP)

REACH = Path(SYNTHETIC).resolve()


@pytest.fixture
def tree(tmp_path):
    """tmp/db/{a.xml, sub/b.XML, notes.txt}: two motions (copies of the synthetic clip)."""
    (tmp_path / "db" / "sub").mkdir(parents=True)
    shutil.copy(REACH, tmp_path / "db" / "a.xml")
    shutil.copy(REACH, tmp_path / "db" / "sub" / "b.XML")
    (tmp_path / "db" / "notes.txt").write_text("not a motion")
    return tmp_path


def test_a_directory_is_searched_recursively_and_named_relative_to_it(tree):
    items = collect_items([str(tree / "db")])
    db = tree / "db"
    assert [(i.out, i.motion) for i in items] == [("a", db / "a.xml"), ("sub/b", db / "sub" / "b.XML")]
    assert collect_items(["synthetic_reach.xml"], data_dir=SYNTHETIC_CLIP.parent) == [
        BatchItem(REACH, "synthetic_reach")
    ]


def test_a_plain_list_and_a_yaml_manifest_with_overrides(tree, monkeypatch):
    monkeypatch.chdir(tree)
    (tree / "list.txt").write_text("# two motions\ndb/a.xml\n\ndb/sub  # a directory\n")
    assert [i.out for i in collect_items(["list.txt"])] == ["db/a", "b"]
    (tree / "mine.yaml").write_text("name: mine\n")
    (tree / "m.yaml").write_text(
        "motions:\n  - db/a.xml\n"
        "  - {file: db/a.xml, arm: both, tolerance: 0.2, variants: [kinetic], config: mine.yaml, out: a_both}\n"
    )
    plain, custom = collect_items(["m.yaml"])
    assert plain == BatchItem((tree / "db" / "a.xml").resolve(), "db/a")
    a = (tree / "db" / "a.xml").resolve()
    assert custom == BatchItem(a, "a_both", "both", tree / "mine.yaml", 0.2, ("kinetic",))


@pytest.mark.parametrize(
    "manifest, message",
    [
        ("- {file: db/a.xml, arms: left}", "motions[0]: unknown key(s) ['arms']; allowed: file, arm"),
        ("- {file: db/a.xml, arm: up}", "motions[0].arm: 'up' is not allowed; choose one of right, left, both"),
        ("- {file: db/a.xml, tolerance: -1}", "motions[0].tolerance: must be a finite number > 0"),
        ("- {file: db/a.xml, out: ../x}", "motions[0].out: '../x' must be a relative path inside DIR"),
        ("- {file: db/nope.xml}", "motions[0].file 'db/nope.xml' not found"),
        ("- [db/a.xml]", "motions[0]: give a path, or a mapping with 'file'"),
        ("- db/a.xml\n- {file: db/sub/b.XML, out: db/a}", "would both write DIR/db/a/"),
    ],
)
def test_a_bad_manifest_entry_is_refused_with_where_and_how(tree, monkeypatch, manifest, message):
    monkeypatch.chdir(tree)
    (tree / "m.yaml").write_text(manifest + "\n")
    with pytest.raises(ConfigFileError, match=message.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        collect_items(["m.yaml"])


def test_no_motions_and_missing_inputs_are_bad_input(tree):
    (tree / "empty").mkdir()
    with pytest.raises(ConfigFileError, match="no MMM .xml motion found"):
        collect_items([str(tree / "empty")])
    with pytest.raises(ConfigFileError, match="input 'nowhere' not found"):
        collect_items(["nowhere"], data_dir=tree)


def test_the_hash_follows_the_config_the_arm_and_the_file(tree):
    options = BatchOptions(out=tree / "out", variants="kinetic")
    item = collect_items([str(tree / "db" / "a.xml")])[0]
    (first,) = plan([item], options)
    assert plan([item], options)[0].config_hash == first.config_hash
    for other in (BatchOptions(tree, variants="kinetic,inv"), BatchOptions(tree, variants="kinetic", arm="left")):
        assert plan([item], other)[0].config_hash != first.config_hash
    with open(item.motion, "a") as handle:
        handle.write("\n")  # the same config, another recording
    assert plan([item], options)[0].config_hash != first.config_hash
    with pytest.raises(ConfigFileError, match=r"a.xml \(DIR/a\): --variants: unknown \['nope'\]"):
        plan([item], BatchOptions(out=tree / "out", variants="nope"))


def test_the_manifest_keeps_each_motions_last_line_and_skips_a_torn_one(tmp_path):
    lines = [{"motion": "a", "status": "failed"}, {"motion": "b", "status": "done"}, {"motion": "a", "status": "done"}]
    (tmp_path / "manifest.jsonl").write_text("".join(json.dumps(r) + "\n" for r in lines) + '{"motion": "c", "sta')
    assert read_manifest(tmp_path) == {"a": lines[2], "b": lines[1]}


def test_bad_batch_input_is_refused_before_ray_starts(tree, capsys):
    from geodesic_transfer.cli import main

    out = tree / "out"
    assert main(["--quiet", "batch", "nowhere.xml", "--out", str(out)]) == EXIT_BAD_INPUT
    assert "input 'nowhere.xml' not found" in capsys.readouterr().err
    assert main(["--quiet", "batch", str(tree / "db"), "--variants", "nope", "--out", str(out)]) == EXIT_BAD_INPUT
    assert "--variants: unknown ['nope']" in capsys.readouterr().err
    assert main(["--quiet", "batch", str(tree / "db"), "--workers", "0", "--out", str(out)]) == EXIT_BAD_INPUT
    assert not out.exists()
    (out / "mine").mkdir(parents=True)  # not a batch directory (no manifest.jsonl)
    assert main(["--quiet", "batch", str(tree / "db"), "--out", str(out)]) == EXIT_BAD_INPUT
    assert "exists and is not empty; pass --overwrite" in capsys.readouterr().err

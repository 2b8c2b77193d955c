"""Experiment configs are loaded strictly; bad input is refused before any work starts."""

from pathlib import Path

import pytest
import torch

from geodesic_transfer.config.loading import load_experiment
from geodesic_transfer.errors import ConfigFileError
from geodesic_transfer.pipeline.reproduce import EXPERIMENTS
from geodesic_transfer.resources import CONFIG_DIR, SYNTHETIC_CLIP

SYNTHETIC = str(SYNTHETIC_CLIP)


def base():
    return {
        "name": "t",
        "scene": {
            "start": {"joints": [0.0] * 8},
            "goal": {"joints": [0.1] * 8},
            "obstacles": [{"type": "box", "center": [0.7, 0, 0.8], "size": [0.3, 1, 0.04]}],
        },
        "variants": {"inv": {"barrier": "inv"}},
    }


def test_every_shipped_config_loads():
    for name in EXPERIMENTS:
        config = load_experiment(CONFIG_DIR / f"{name}.yaml")
        assert config.name == name and config.variants
        kinds = {v.metric for v in config.variants.values()}
        assert {"kinetic", "barrier"} <= kinds
    motion_configs = [n for n in EXPERIMENTS if load_experiment(CONFIG_DIR / f"{n}.yaml").scene.motion]
    assert motion_configs == ["reaching", "waving_short", "waving_long", "hand_to_mouth", "waving_long_obstacle"]
    # the scenes beyond the paper load too (transfer.yaml is the template of `transfer`)
    others = sorted(p.stem for p in CONFIG_DIR.glob("*.yaml") if p.stem not in EXPERIMENTS)
    assert others == ["arms_crossing_both", "post", "transfer"]
    both = load_experiment(CONFIG_DIR / "arms_crossing_both.yaml")
    assert both.robot.arm == "both" and len(both.scene.start.joints) == len(both.scene.goal.joints) == 16
    post = load_experiment(CONFIG_DIR / "post.yaml")
    assert (
        post.variants["compact_from_inv"].initial_guess == "inv" and post.variants["compact"].n == 1
    )  # the default, written out


@pytest.mark.parametrize(
    "mutate, message",
    [
        (
            lambda c: c["variants"]["inv"].update(sigmaa=1),
            r"variants.inv: unknown key\(s\) sigmaa; allowed keys are: metric, barrier",
        ),
        (lambda c: c["variants"]["inv"].update(sigma="big"), r"variants.inv.sigma: expected a number, got 'big'"),
        (lambda c: c["variants"]["inv"].update(sigma=-1.0), r"variants.inv.sigma: must be a finite number > 0"),
        (lambda c: c["variants"]["inv"].update(sigma=float("nan")), r"variants.inv.sigma: .* > 0, got nan"),
        # parameters without effect are refused, not ignored (and recorded in config.yaml)
        (lambda c: c["variants"]["inv"].update(lam=0.3), r"variants.inv.lam: the inv barrier takes sigma only"),
        (
            lambda c: c["variants"]["inv"].update(joint_limits={"d0": 0.2}),
            r"variants.inv.joint_limits.d0: the inv barrier takes sigma only; remove d0",
        ),
        (
            lambda c: c["variants"].update(k={"metric": "kinetic", "sigma": 5.0}),
            r"variants.k.sigma: does not apply to metric: kinetic \(it has no barrier\)",
        ),
        (
            lambda c: c["variants"].update(k={"metric": "collision_ik", "damping": -1.0}),
            r"variants.k.damping: does not apply to metric: collision_ik",
        ),
        (
            lambda c: c["variants"].update(k={"metric": "kinetic", "weights": {"position": 2.0}}),
            r"variants.k.weights: CollisionIK weights do not apply to metric: kinetic",
        ),
        (
            lambda c: c["variants"].update(k={"metric": "collision_ik", "weights": {"jerk": -0.1}}),
            r"variants.k.weights.jerk: must be a finite weight >= 0",
        ),
        (
            lambda c: c["variants"].update(k={"metric": "collision_ik", "weights": {"speed_limit": 0}}),
            r"variants.k.weights.speed_limit: must be a finite number > 0",
        ),
        (
            lambda c: c["variants"].update(k={"metric": "collision_ik", "weights": {"speed": 1.0}}),
            r"variants.k.weights: unknown key\(s\) speed; allowed keys are: position, orientation",
        ),
        # YAML 1.1 reads yes / no / on / off as booleans: not a variant name
        (
            lambda c: c["variants"].update({True: {"metric": "kinetic"}}),
            r"variants: a key is read as the bool True, not as a name .*quote it, e.g. \"yes\"",
        ),
        (
            lambda c: c.update(robot={"limits": {"arm_t12_joint_r1": [float("-inf"), float("inf")]}}),
            r"robot.limits.arm_t12_joint_r1: must be two finite numbers",
        ),
        (lambda c: c.update(robot={"name": "armar7"}), r"robot.name: unknown robot 'armar7'; known robots are armar6"),
        (
            lambda c: (
                c.update(robot={"name": "panda", "arm": "arm", "other_arm": [0.0] * 7}),
                c["scene"].pop("obstacles"),
            ),
            r"robot.other_arm: robot 'panda' has no collision model",
        ),
        (
            lambda c: c["scene"]["obstacles"].append(
                {"type": "capsule", "a": [2, 0, 1], "b": [2, 0, 1], "radius": 0.05}
            ),
            r"scene.obstacles\[1\].b: equals a \(a zero-length capsule\)",
        ),
        (lambda c: c["scene"].update(duration=10**400), r"scene.duration: 1000.* is too large for a number"),
        (
            lambda c: c["scene"]["obstacles"][0].update(size=[0.3, -1, 0.04]),
            r"scene.obstacles\[0\].size: must be 3 positive numbers",
        ),
        (
            lambda c: c["scene"]["obstacles"].append({"type": "sphere", "center": [0, 0, 1], "radius": -0.1}),
            r"scene.obstacles\[1\].radius: must be a positive number",
        ),
        (
            lambda c: c["scene"]["obstacles"].append({"type": "cone"}),
            r"scene.obstacles\[1\].type: 'cone' is not allowed",
        ),
        (lambda c: c.update(colour="red"), r"<top level>: unknown key\(s\) colour"),
        (lambda c: c.update(solver={"starts": 0}), r"solver.starts: must be >= 1"),
        (lambda c: c["variants"]["inv"].update(damping=0.0), r"variants.inv.damping: must be a finite number > 0"),
        (lambda c: c["scene"].pop("goal"), r"scene: a single-geodesic scene needs both 'start' and 'goal'"),
        (lambda c: c["scene"].update(motion={"file": "x.xml"}), r"scene: give either 'start' and 'goal'"),
        (lambda c: c["variants"].update(exp={"barrier": "exp"}), r"variants.exp.lam: the exp barrier needs lam > 0"),
        (lambda c: c.update(robot={"arm": "middle"}), r"robot.arm: 'middle' is not allowed"),
        (lambda c: c.update(robot={"other_arm": [0.0] * 7 + [float("nan")]}), r"robot.other_arm\[7\]: must be finite"),
        # an optional field's own error comes through (it used to be 'expected a mapping or NoneType')
        (lambda c: c["scene"].update(start={"jionts": [0.0] * 8}), r"scene.start: unknown key\(s\) jionts"),
        (lambda c: c["scene"]["start"].update(hand=[0.6, -0.3, 0.6]), r"scene.start: give exactly one of 'joints'"),
        # checked by the obstacle parser and by the barrier constructors, before any work
        (
            lambda c: c["scene"]["obstacles"].append(
                {"type": "sphere", "center": [0, 0, 1], "radius": 0.1, "rpy": [0, 0, 1]}
            ),
            r"scene.obstacles\[1\].rpy: unknown field for a sphere",
        ),
        (
            lambda c: c["scene"]["obstacles"][0].update(rpy=[0.0, float("inf"), 0.0]),
            r"scene.obstacles\[0\].rpy: must be 3 finite numbers",
        ),
        (
            lambda c: c["variants"]["inv"].update(self_collision={"sigma": -1.0}),
            r"variants.inv.self_collision.sigma: must be a finite number > 0, got -1.0",
        ),
        (
            lambda c: c["variants"].update(p={"barrier": "inv_pow", "n": 0}),
            r"variants.p.n: must be an integer >= 1, got 0",
        ),
        # obstacles need a collision model: for the Panda they would be neither avoided nor scored
        (
            lambda c: c.update(robot={"name": "panda", "arm": "arm"}),
            r"scene.obstacles: robot 'panda' has no collision model \(robots with one: armar6, g1, talos\)",
        ),
        (lambda c: c["scene"].update(duration=float("inf")), r"scene.duration: must be a finite number > 0"),
        (
            lambda c: c["scene"]["start"]["joints"].__setitem__(2, float("nan")),
            r"scene.start.joints\[2\]: must be a finite number",
        ),
        (lambda c: c.update(robot={"torso_height": float("nan")}), r"robot.torso_height: must be a finite number"),
        (
            lambda c: (
                c.update(robot={"name": "panda", "arm": "arm", "torso_height": -0.2}),
                c["scene"].pop("obstacles"),
            ),
            r"robot.torso_height: applies to robots with a torso joint \(ARMAR-6\); robot 'panda' has none",
        ),
        (
            lambda c: c["variants"]["inv"].update(
                joint_limits={"enabled": False}, self_collision={"enabled": False}, obstacles={"enabled": False}
            ),
            r"variants.inv: a barrier variant with every term disabled has no barrier",
        ),
        (
            lambda c: c["variants"].update(
                exp={"barrier": "exp", "joint_limits": {"lam": 0.1}, "self_collision": {"lam": 0.1}}
            ),
            r"variants.exp.lam: the exp barrier needs lam > 0 \(here or in variants.exp.obstacles.lam\)",
        ),
        (lambda c: c.update(paper={"collisions": {"inv": 0}}), r"paper.collisions: is not a score; scores are:"),
        (
            lambda c: c.update(scene={"motion": {"file": "x.xml", "start_frame": 100, "end_frame": 50}}),
            r"scene.motion.end_frame: must be > start_frame \(100\)",
        ),
        (
            lambda c: c.update(scene={"motion": {"file": "x.xml", "tolerance": float("inf")}}),
            r"scene.motion.tolerance: must be a finite number > 0",
        ),
        (
            lambda c: c["variants"].update(p={"barrier": "inv_pow"}),
            r"variants.p: barrier 'inv_pow' is missing required parameter\(s\) n; .* add e.g. n: 1\.$",
        ),
        # a continuation names an earlier geodesic variant
        (
            lambda c: c["variants"].update(
                c={"barrier": "compact", "d0": 0.2, "initial_guess": "later"}, later={"metric": "kinetic"}
            ),
            r"variants.c.initial_guess: 'later' is not a variant listed before 'c' \(variants run in the order "
            r"given: inv, c, later\)",
        ),
        # the region metric's construction: relative to M, and the softmin aggregation
        (
            lambda c: c["variants"]["inv"].update(scale="kinetic", form="isotropic"),
            r"variants.inv.scale: scale: kinetic applies to form: rank_one only \(here form: isotropic\)",
        ),
        (lambda c: c["variants"]["inv"].update(scale="mass"), r"variants.inv.scale: 'mass' is not allowed"),
        (lambda c: c["variants"]["inv"].update(aggregation="min"), r"variants.inv.aggregation: 'min' is not allowed"),
        (
            lambda c: c["variants"]["inv"].update(temperature=0.01),
            r"variants.inv.temperature: the temperature applies to aggregation: softmin only",
        ),
        (
            lambda c: c["variants"]["inv"].update(aggregation="softmin", temperature=-1.0),
            r"variants.inv.temperature: must be a finite number > 0 \(m\)",
        ),
        (
            lambda c: c["variants"]["inv"].update(aggregation="softmin", form="pullback"),
            r"variants.inv.aggregation: aggregation: softmin needs a direction per region",
        ),
        (
            lambda c: c["variants"].update(k={"metric": "kinetic", "scale": "kinetic"}),
            r"variants.k.scale: does not apply to metric: kinetic",
        ),
        (
            lambda c: c["variants"]["inv"].update(initial_guess="inv"),
            r"variants.inv.initial_guess: 'inv' is not a variant listed before 'inv'",
        ),
        (
            lambda c: c["variants"].update(
                cik={"metric": "collision_ik"}, c={"barrier": "inv", "initial_guess": "cik"}
            ),
            r"variants.c.initial_guess: 'cik' is CollisionIK, which solves no geodesics",
        ),
        (
            lambda c: c["variants"].update(cik={"metric": "collision_ik", "initial_guess": "inv"}),
            r"variants.cik.initial_guess: CollisionIK solves no geodesics; remove initial_guess",
        ),
    ],
)
def test_bad_configs_name_the_yaml_path(mutate, message):
    config = base()
    mutate(config)
    with pytest.raises(ConfigFileError, match=message):
        load_experiment(config)


def test_missing_motion_names_the_data_directory(tmp_path):
    config = base()
    config["scene"] = {"motion": {"file": "kit/nope.xml"}}
    config["data_dir"] = str(tmp_path)
    loaded = load_experiment(config)
    with pytest.raises(
        ConfigFileError, match=rf"scene.motion.file: 'kit/nope.xml' not found \(searched .*data directory {tmp_path}"
    ):
        loaded.existing_motion_path()


def test_start_inside_an_obstacle_is_refused_before_solving():
    from geodesic_transfer.pipeline.experiment import run_experiment

    config = load_experiment(CONFIG_DIR / "table.yaml")
    raw = base()
    raw["scene"]["start"] = {"joints": list(config.scene.start.joints)}
    raw["scene"]["goal"] = {"joints": list(config.scene.goal.joints)}
    # a box around the start hand position
    raw["scene"]["obstacles"] = [{"type": "sphere", "center": [0.65, -0.3, 0.62], "radius": 0.2}]
    raw["evaluation"] = {"mesh_check": False}
    with pytest.raises(ConfigFileError, match=r"scene.start: the configuration is in an obstacle"):
        run_experiment(load_experiment(raw), log=lambda m: None)
    raw["scene"]["start"] = {"joints": [3.0] + [0.0] * 7}
    raw["scene"]["obstacles"] = []
    with pytest.raises(ConfigFileError, match=r"scene.start: joint 'arm_t12_joint_r1' = 3 is outside its limits"):
        run_experiment(load_experiment(raw), log=lambda m: None)


def test_report_puts_ours_beside_the_paper():
    from geodesic_transfer.pipeline.reproduce import report_markdown

    results = {
        "table": {
            "kinetic": {"obstacle_collision_pct": 68.2, "length_kinetic": 2.4},
            "inv": {
                "obstacle_collision_pct": 0.0,
                "length_kinetic": 4.3,
                "certified": True,
                "min_distance_m": 0.0125,
                "keypose_error_m": 0.0128,
                "velocity_limit_ratio": 0.613,
            },
        }
    }
    paper = {"table": {"obstacle_collision_pct": {"kinetic": 64, "inv_paper": 0}}}
    text = report_markdown(results, paper, {"waving_long": "motion file not found"})
    assert "| table | 68.20 (64) | n/a | n/a (0) | 0.00 | n/a |" in text
    assert "| throwing (paper only) |" in text and "**waving_long**: motion file not found" in text
    assert "(paper only)" not in report_markdown(results, paper, {}, paper_only_rows=False)
    # the certified column says why M and the exponential barrier always read "no"
    assert "Only a variant with a strict barrier (inv, log, inv_pow, compact) can be certified" in text
    # distances in metres to 0.1 mm (12.5 and 12.8 mm would both read 0.01), the rest to 0.01
    assert "| table | G, b_inv rel. M | yes | n/a | 0.0125 | 0.0128 | n/a | 0.61 |" in text


def test_robot_arm_and_motion_arm_must_agree():
    raw = {"name": "t", "robot": {"arm": "right"}, "variants": {"inv": {"barrier": "inv"}}}
    raw["scene"] = {"motion": {"file": "kit/wave_left01.xml", "arm": "left"}}
    with pytest.raises(ConfigFileError, match=r"robot.arm: is 'right' but scene.motion.arm is 'left'"):
        load_experiment(raw)
    raw["robot"]["arm"] = "left"
    assert load_experiment(raw).robot.arm == "left"


def test_hand_targets_are_solved_by_ik_and_unreachable_ones_refused():
    """``start``/``goal`` given as world hand positions: the key configurations put the hand
    there (within the IK's 5 mm reach tolerance); a target out of reach names its YAML path."""
    from geodesic_transfer.collision.obstacles import base_from_world
    from geodesic_transfer.pipeline.experiment import build_arm
    from geodesic_transfer.pipeline.keys import single_scene_keys
    from geodesic_transfer.robot.frames import transform_points

    raw = base()
    hands = {"start": [0.65, -0.30, 0.62], "goal": [0.62, -0.25, 1.02]}  # the table scene's
    raw["scene"]["start"], raw["scene"]["goal"] = {"hand": hands["start"]}, {"hand": hands["goal"]}
    config = load_experiment(raw)
    arm = build_arm(config)
    keys = single_scene_keys(arm, config)
    assert keys.q.shape == (2, arm.dof)
    world = transform_points(torch.linalg.inv(base_from_world(arm)), arm.link_pose(keys.q)[:, :3, 3])
    reached = torch.linalg.norm(world - torch.tensor([hands["start"], hands["goal"]], dtype=torch.float64), dim=-1)
    assert float(reached.max()) < 5e-3
    raw["scene"]["goal"] = {"hand": [3.0, 0.0, 1.0]}
    with pytest.raises(ConfigFileError, match=r"scene.goal.hand: \[3.0, 0.0, 1.0\] is out of reach"):
        single_scene_keys(arm, load_experiment(raw))


def test_solver_section_sets_the_solver_settings():
    from geodesic_transfer.config.strict import load_yaml
    from geodesic_transfer.pipeline.experiment import solver_settings

    raw = load_yaml(CONFIG_DIR / "table.yaml")
    raw["solver"] = {"num_samples": 16, "starts": 3}
    settings = solver_settings(load_experiment(raw))  # inv continues from M: M gets the starts
    assert (settings.num_samples, settings.starts, settings.num_control_points) == (16, 3, 6)


def test_variant_damping_reaches_the_region_terms():
    from geodesic_transfer.config.strict import load_yaml
    from geodesic_transfer.pipeline.experiment import prepare_scene
    from geodesic_transfer.pipeline.variants import build_metric

    raw = load_yaml(CONFIG_DIR / "table.yaml")
    raw["variants"]["inv"]["damping"] = 0.01
    raw["evaluation"] = {"mesh_check": False}
    config = load_experiment(raw)
    scene = prepare_scene(config, log=lambda m: None)
    metric = build_metric(scene.arm, config.variants["inv"], scene.self_provider, scene.obstacle_provider)
    assert [t.damping for t in metric.terms if hasattr(t, "damping")] == [0.01, 0.01]
    assert config.variants["exp"].damping == 1e-4  # the default


def test_exp_lam_given_in_every_enabled_term_is_enough():
    config = base()
    config["variants"]["exp"] = {
        "barrier": "exp",
        "joint_limits": {"lam": 0.1},
        "self_collision": {"lam": 0.2},
        "obstacles": {"enabled": False},
    }
    variant = load_experiment(config).variants["exp"]
    assert (
        variant.barrier_params("joint_limits")["lam"] == 0.1 and variant.barrier_params("self_collision")["lam"] == 0.2
    )


def test_a_key_given_twice_is_refused(tmp_path):
    from geodesic_transfer.config.strict import load_yaml

    path = tmp_path / "twice.yaml"
    path.write_text("name: t\nvariants:\n  kinetic: {metric: kinetic}\nvariants:\n  inv: {barrier: inv}\n")
    with pytest.raises(ConfigFileError, match=r"found the key 'variants' twice \(first line 2\)"):
        load_yaml(path)
    # an unhashable key is still yaml's own "unhashable key" error (bad input), not a crash
    path.write_text("? [1, 2]\n: x\n")
    with pytest.raises(ConfigFileError, match="found unhashable key"):
        load_yaml(path)


def test_config_files_that_are_not_yaml_text_are_refused_with_the_reason(tmp_path):
    from geodesic_transfer.config.strict import load_yaml

    latin1 = tmp_path / "latin1.yaml"
    latin1.write_bytes(b"name: t\xe9ble\n")
    with pytest.raises(ConfigFileError, match=r"latin1.yaml' is not UTF-8 text \(byte 7"):
        load_yaml(latin1)
    empty = tmp_path / "empty.yaml"
    empty.write_text("# only a comment\n")
    with pytest.raises(ConfigFileError, match=r"empty.yaml' is empty"):
        load_yaml(empty)
    with pytest.raises(ConfigFileError, match=r"is a directory; give a YAML file"):
        load_yaml(tmp_path)
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: [t\n")
    with pytest.raises(ConfigFileError, match=rf"(?s)is not valid YAML: .*in \"{broken}\", line"):
        load_yaml(broken)  # the file's name, not "<unicode string>"


def test_numbers_in_scientific_notation_are_numbers(tmp_path):
    """YAML 1.2 reads 1e-4 as a number; PyYAML's YAML 1.1 resolver would make it the string
    '1e-4', which the strict loader then refused as 'expected a number'."""
    from geodesic_transfer.config.strict import load_yaml

    path = tmp_path / "sci.yaml"
    path.write_text("a: 1e-4\nb: 5E3\nc: -2e+3\nd: 1.0e-4\ne: .5\nf: .inf\ng: 12\nh: 1e\ni: '1e-4'\n")
    assert load_yaml(path) == {
        "a": 1e-4,
        "b": 5e3,
        "c": -2e3,
        "d": 1e-4,
        "e": 0.5,
        "f": float("inf"),
        "g": 12,
        "h": "1e",
        "i": "1e-4",
    }
    raw = base()
    raw["variants"]["inv"]["damping"] = "1e-4"
    with pytest.raises(ConfigFileError, match="variants.inv.damping: expected a number, got '1e-4'"):
        load_experiment(raw)  # a quoted string stays a string
    (tmp_path / "t.yaml").write_text(
        "name: t\nscene: {start: {joints: [0, 0, 0, 0, 0.1, 0, 0, 0]}, goal: {joints: [0.1, 0, 0, 0, 0.1, 0, 0, 0]}}\n"
        "variants: {inv: {barrier: inv, damping: 1e-4}}\n"
    )
    assert load_experiment(tmp_path / "t.yaml").variants["inv"].damping == 1e-4


def test_the_held_arm_and_the_motion_frames_are_checked_before_solving():
    from geodesic_transfer.pipeline.experiment import run_experiment

    config = load_experiment(CONFIG_DIR / "table.yaml")
    raw = base()
    raw["scene"] = {
        "start": {"joints": list(config.scene.start.joints)},
        "goal": {"joints": list(config.scene.goal.joints)},
    }
    raw["evaluation"] = {"mesh_check": False}
    raw["robot"] = {"other_arm": [0.0] * 7 + [3.0]}
    with pytest.raises(
        ConfigFileError, match=r"robot.other_arm\[7\]: 3.0 is outside the limits \[-1.52, 1.52\] of arm_t8"
    ):
        run_experiment(load_experiment(raw), log=lambda m: None)
    raw["robot"] = {"other_arm": [0.0, 0.0]}
    with pytest.raises(ConfigFileError, match=r"robot.other_arm: 2 values given; the left arm has 8 joints"):
        run_experiment(load_experiment(raw), log=lambda m: None)
    motion = {"file": SYNTHETIC, "start_frame": 100000}
    moving = {"name": "m", "scene": {"motion": motion}, "variants": {"k": {"metric": "kinetic"}}, "data_dir": "."}
    with pytest.raises(ConfigFileError, match=r"scene.motion.start_frame: 100000 is beyond the motion's \d+ frames"):
        run_experiment(load_experiment(moving), log=lambda m: None)
    motion.update(start_frame=0, end_frame=100000)  # used to be cut silently to the motion's end
    with pytest.raises(ConfigFileError, match=r"scene.motion.end_frame: 100000 is beyond the motion's \d+ frames"):
        run_experiment(load_experiment(moving), log=lambda m: None)


def test_a_written_config_reads_back_as_written(tmp_path):
    """A run's config.yaml is dumped with the loader's number syntax: a name that looks like
    a number (a transfer named after 1e5.xml) is quoted, not read back as 100000.0."""
    from geodesic_transfer.config.strict import dump_yaml, load_yaml, to_plain

    raw = base()
    raw["name"] = "1e5"
    raw["variants"] = {"1e3": {"metric": "kinetic"}, "inv": {"barrier": "inv", "damping": 1e-4}}
    config = load_experiment(raw)
    path = tmp_path / "config.yaml"
    path.write_text(dump_yaml(to_plain(config)))
    assert "name: '1e5'" in path.read_text()
    assert load_experiment(path) == config and load_yaml(path) == to_plain(config)


def test_an_arm_the_robot_lacks_is_named_where_the_config_sets_it():
    """A motion scene takes the arm from scene.motion.arm; the robot's refusal names that
    field, not robot.arm (which the config does not set)."""
    from geodesic_transfer.pipeline.experiment import build_arm

    motion = {"file": SYNTHETIC, "arm": "right"}
    raw = {
        "name": "m",
        "robot": {"name": "panda"},
        "scene": {"motion": motion},
        "variants": {"k": {"metric": "kinetic"}},
    }
    with pytest.raises(ConfigFileError, match=r"^scene.motion.arm: robot 'panda' has no arm 'right'"):
        build_arm(load_experiment(raw))


def test_the_default_data_directory_comes_from_the_environment(monkeypatch, tmp_path, capsys):
    """--data-dir, else the config's data_dir, else $GEODESIC_TRANSFER_DATA; without any of
    them a relative motion is refused naming the three (the package has no default)."""
    from geodesic_transfer.cli import main
    from geodesic_transfer.config.data_dir import DATA_ENV, default_data_dir

    monkeypatch.setenv(DATA_ENV, str(tmp_path))
    assert default_data_dir() == tmp_path
    config = load_experiment(CONFIG_DIR / "reaching.yaml")
    assert config.data_dir == str(tmp_path.resolve())  # resolved when the config loads
    assert config.motion_path == tmp_path.resolve() / config.scene.motion.file
    elsewhere = load_experiment(CONFIG_DIR / "reaching.yaml", data_dir="elsewhere")  # --data-dir wins
    assert elsewhere.motion_path == Path("elsewhere").resolve() / config.scene.motion.file
    assert load_experiment(CONFIG_DIR / "table.yaml").motion_path is None
    monkeypatch.delenv(DATA_ENV)
    assert default_data_dir() is None
    three = (
        "is relative to the data directory, and none is set: pass --data-dir DIR, set data_dir in the "
        "config, or set the environment variable GEODESIC_TRANSFER_DATA=DIR (DIR: your KIT download, "
        "holding kit/ and mmm/); or give the file's path."
    )
    with pytest.raises(ConfigFileError) as refused:
        load_experiment(CONFIG_DIR / "reaching.yaml")
    assert str(refused.value) == f"scene.motion.file: '{config.scene.motion.file}' " + three
    assert main(["--quiet", "experiment", "reaching", "--out", str(tmp_path / "r")]) == 2
    assert f"error: scene.motion.file: '{config.scene.motion.file}' {three}" in capsys.readouterr().err
    assert main(["--quiet", "transfer", "kit/a.xml", "--out", str(tmp_path / "t")]) == 2
    assert f"error: motion file 'kit/a.xml' not found in the current directory; it {three}" in capsys.readouterr().err
    shipped = load_experiment(dict(raw_motion_config(), scene={"motion": {"file": SYNTHETIC}}))
    assert shipped.motion_path == SYNTHETIC_CLIP  # an absolute file needs no data directory


def raw_motion_config() -> dict:
    return {"name": "m", "variants": {"k": {"metric": "kinetic"}}}


def test_collision_ik_weights_come_from_the_config():
    """A collision_ik variant's weights are the baseline's own, defaults where not given."""
    from geodesic_transfer.baselines.collision_ik import CollisionIKWeights

    config = load_experiment(CONFIG_DIR / "table.yaml")
    weights = config.variants["collision_ik"].weights
    assert isinstance(weights, CollisionIKWeights)
    data = {
        "name": "w",
        "robot": {"name": "armar6", "arm": "right"},
        "scene": {
            "start": {"joints": [0.6, 0.3, -0.1, 0.2, 0.1, -0.6, 0.5, -1.2]},
            "goal": {"joints": [0.7, 0.3, -0.1, 0.2, 0.1, -0.6, 0.5, -1.2]},
        },
        "variants": {"c": {"metric": "collision_ik", "weights": {"orientation": 0.0, "speed_limit": 3.0}}},
    }
    got = load_experiment(data).variants["c"].weights
    assert got.orientation == 0.0 and got.speed_limit == 3.0 and got.position == CollisionIKWeights().position


def test_retarget_section_is_validated():
    data = {
        "name": "r",
        "robot": {"name": "armar6", "arm": "right"},
        "scene": {"motion": {"file": "/nonexistent/m.xml"}},
        "variants": {"k": {"metric": "kinetic"}},
        "retarget": {"orientation": True, "orientation_weight": 0.05},
    }
    got = load_experiment(data).retarget
    assert got.orientation and got.orientation_weight == 0.05
    for bad, message in (
        ({"orientation_weight": -1.0, "orientation": True}, r"retarget.orientation_weight: must be a finite number"),
        ({"orientation_weight": 0.3}, r"retarget.orientation_weight: applies with orientation: true only"),
        ({"joint_margin": float("nan")}, r"retarget.joint_margin: must be a finite number >= 0"),
    ):
        with pytest.raises(ConfigFileError, match=message):
            load_experiment({**data, "retarget": bad})


def test_retarget_applies_to_motion_scenes_only():
    import yaml

    data = yaml.safe_load((CONFIG_DIR / "table.yaml").read_text())
    with pytest.raises(ConfigFileError, match=r"retarget: applies to a motion scene only"):
        load_experiment({**data, "retarget": {"orientation": True}})


def test_retarget_orientation_reaches_the_key_pose_ik():
    """retarget.orientation: true makes the IK match the hand orientation (errors reported,
    small), false leaves it free (no orientation errors)."""
    import yaml

    from geodesic_transfer.pipeline.experiment import prepare_scene

    data = yaml.safe_load((CONFIG_DIR / "transfer.yaml").read_text())
    data["scene"]["motion"]["file"] = str(SYNTHETIC_CLIP)
    data["evaluation"] = {"mesh_check": False}
    errors = {}
    for on in (False, True):
        config = load_experiment({**data, "retarget": {"orientation": on}})
        keys = prepare_scene(config, log=lambda _: None).key_configurations
        errors[on] = keys.info["robot_keys"].orientation_errors_rad
    assert bool(torch.isnan(errors[False]).all())
    assert float(errors[True].max()) < 0.1  # rad

"""The report's timing section: both timings per variant and one sentence per experiment."""

from geodesic_transfer.pipeline.timing_report import timing_section


def test_timing_section_states_the_duration_ratio():
    inv = {
        "human_duration_s": 4.23,
        "executable_duration_s": 15.04,
        "duration_ratio": 3.5556,
        "velocity_limit_ratio": 11.64,
        "acceleration_limit_ratio": 120.98,
        "torque_limit_ratio": 1.55,
        "executable_velocity_limit_ratio": 1.0,
        "executable_acceleration_limit_ratio": 0.9999,
        "executable_torque_limit_ratio": 0.34,
    }
    ik = {"human_duration_s": 4.23, "velocity_limit_ratio": 9.0, "acceleration_limit_ratio": 50.0}
    lines = timing_section({"reaching": {"inv": inv, "collision_ik": ik}, "old": {"inv": {"geodesics": 1}}})
    assert "| reaching | inv | 4.23 | 15.04 | 3.56 | 11.64 | 120.98 | 1.55 | 1.00 | 1.00 | 0.34 |" in lines
    assert "| reaching | collision_ik | 4.23 | n/a | n/a | 9.00 | 50.00 | n/a | n/a | n/a | n/a |" in lines
    assert not any(line.startswith("| old |") for line in lines)  # a run without timing scores
    sentence = [line for line in lines if line.startswith("- **reaching**")]
    assert sentence == [
        "- **reaching** (inv): the robot needs 3.56x the human's time (15.04 s instead of 4.23 s) within "
        "its limits; at the human's pace its peak joint speed would be 11.6x, its peak acceleration "
        "121.0x and its peak torque 1.55x the limit."
    ]


def test_console_says_when_the_human_timing_is_not_executable():
    from geodesic_transfer.pipeline.executable import not_executable_message

    scores = {
        "human_timing_executable": False,
        "velocity_limit_ratio": 4.48,
        "acceleration_limit_ratio": 7.05,
        "torque_limit_ratio": 0.23,
        "human_duration_s": 2.0,
        "executable_duration_s": 3.79,
        "duration_ratio": 1.895,
    }
    assert not_executable_message("table", "inv", "armar6/right", scores) == (
        "[table] inv: the human-timed trajectory is NOT executable on armar6/right: velocity 4.48x, "
        "acceleration 7.05x the limits; the executable trajectory takes 3.79 s (1.90x the human's 2.00 s)."
    )
    assert not_executable_message("table", "inv", "armar6/right", {**scores, "human_timing_executable": True}) is None

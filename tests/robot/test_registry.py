"""The robots shipped with Python packages: a robot of an optional extra that is not
installed is refused naming the extra, and ``robots`` lists it as unavailable."""

import importlib.metadata

import pytest

from geodesic_transfer.errors import RobotModelError
from geodesic_transfer.robot import load_robot
from geodesic_transfer.robot.registry import robots_report


@pytest.fixture
def no_robot_data(monkeypatch):
    real = importlib.metadata.distribution

    def distribution(name):
        if name == "example-robot-data":
            raise importlib.metadata.PackageNotFoundError(name)
        return real(name)

    monkeypatch.setattr(importlib.metadata, "distribution", distribution)


def test_the_panda_without_its_extra_names_the_extra(no_robot_data):
    message = (
        "this robot's URDF comes with the optional extra [robots] (the package 'example-robot-data'): "
        "pip install 'geodesic-transfer[robots]'"
    )
    with pytest.raises(RobotModelError) as refused:
        load_robot("panda")
    assert str(refused.value) == message
    report = robots_report()
    assert report["panda/arm"] == {"unavailable": message}
    assert report["armar6/right"]["dof"] == 8

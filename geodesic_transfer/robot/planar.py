"""A planar n-link arm (uniform rods), the 2-DoF robot of the paper's Figs. 3-5."""

from __future__ import annotations

from geodesic_transfer.robot.model import RobotArm
from geodesic_transfer.robot.urdf import parse_urdf


def planar_arm_urdf(lengths=(1.0, 1.0), masses=(1.0, 1.0), limit: float = 3.14) -> str:
    """URDF text of a planar arm rotating about z; rod i has inertia m l^2 / 12 about its CoM."""
    links = ['  <link name="base"/>']
    joints = []
    parent, offset = "base", 0.0
    for i, (length, mass) in enumerate(zip(lengths, masses, strict=True), start=1):
        izz = mass * length**2 / 12
        links.append(
            f'  <link name="link{i}"><inertial><origin xyz="{length / 2} 0 0"/>'
            f'<mass value="{mass}"/><inertia ixx="{izz / 100}" iyy="{izz}" izz="{izz}"/>'
            "</inertial></link>"
        )
        joints.append(
            f'  <joint name="joint{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link{i}"/><origin xyz="{offset} 0 0"/><axis xyz="0 0 1"/>'
            f'<limit lower="{-limit}" upper="{limit}" velocity="3" effort="10"/></joint>'
        )
        parent, offset = f"link{i}", length
    links.append('  <link name="tip"/>')
    joints.append(
        f'  <joint name="tip_joint" type="fixed"><parent link="{parent}"/><child link="tip"/>'
        f'<origin xyz="{offset} 0 0"/></joint>'
    )
    return '<robot name="planar">\n' + "\n".join(links + joints) + "\n</robot>\n"


def planar_arm(lengths=(1.0, 1.0), masses=(1.0, 1.0), limit: float = 3.14) -> RobotArm:
    """A :class:`RobotArm` of the planar arm, base "base", end "tip"."""
    urdf = parse_urdf(planar_arm_urdf(lengths, masses, limit), source="<planar arm>")
    return RobotArm(urdf, "base", "tip", robot="planar", arm=f"{len(lengths)}dof")

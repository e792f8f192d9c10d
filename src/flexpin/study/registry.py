"""Robot descriptions shipped as data by the ``example-robot-data`` wheel, named ``example-robot-data:NAME``.

The wheel has no Python loader: its URDFs and meshes sit under
``<site-packages>/cmeel.prefix/share/example-robot-data/robots``. Mesh paths in those URDFs read
``package://example-robot-data/robots/...``; they resolve with Pinocchio's ``package_dirs`` set to the
``share`` folder (``package_dirs_of`` returns it). ``NAME`` is a short name of :data:`ROBOTS` or a path
relative to ``robots`` (e.g. ``ur_description/urdf/ur5_gripper.urdf``).
"""

from __future__ import annotations

from pathlib import Path

from flexpin.errors import RobotError, nearest

__all__ = ["PREFIX", "ROBOTS", "INSTALL_HINT", "is_registry_name", "share_dir", "resolve_urdf"]

#: The prefix of a registry name in ``robot.urdf``.
PREFIX = "example-robot-data:"
#: Short names and their URDF, relative to ``share/example-robot-data/robots``.
ROBOTS = {
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur3_limited": "ur_description/urdf/ur3_joint_limited_robot.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur5_limited": "ur_description/urdf/ur5_joint_limited_robot.urdf",
    "ur5_gripper": "ur_description/urdf/ur5_gripper.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "ur10_limited": "ur_description/urdf/ur10_joint_limited_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_continuous": "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "z1": "z1_description/urdf/z1.urdf",
    "xarm7": "xarm_description/urdf/xarm7.urdf",
    "kinova": "kinova_description/robots/kinova.urdf",
    "so100": "so_arm_description/urdf/so100.urdf",
}
INSTALL_HINT = "pip install example-robot-data"


def is_registry_name(text: str) -> bool:
    """Whether ``text`` names a robot of the ``example-robot-data`` package."""
    return text.startswith(PREFIX)


def share_dir() -> Path:
    """The ``share`` folder that holds ``example-robot-data/robots`` (the ``package_dirs`` entry).

    Raises:
        RobotError: The package is not installed (the message gives the install command).
    """
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise RobotError(
            f"robot.urdf names {PREFIX}..., but the example-robot-data package is not installed; "
            f"install it with `{INSTALL_HINT}` or give a URDF path"
        ) from None
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    if not (share / "example-robot-data" / "robots").is_dir():
        raise RobotError(
            f"example-robot-data is installed but {str(share / 'example-robot-data' / 'robots')!r} "
            f"is missing; reinstall it with `{INSTALL_HINT} --force-reinstall`"
        )
    return share


def resolve_urdf(text: str) -> tuple[Path, Path]:
    """URDF file and ``package_dirs`` folder of ``example-robot-data:NAME``.

    Args:
        text: ``example-robot-data:NAME``; NAME a key of :data:`ROBOTS` or a path under ``robots``.

    Returns:
        (URDF path, the ``share`` folder for ``package_dirs``).

    Raises:
        RobotError: Package missing, or no such robot (the message lists the short names).
    """
    name = text[len(PREFIX) :].strip()
    robots = share_dir() / "example-robot-data" / "robots"
    rel = ROBOTS.get(name, name)
    urdf = robots / rel
    if not rel.endswith(".urdf") or not urdf.is_file():
        hint = nearest(name, ROBOTS)
        tip = f" (did you mean {PREFIX}{hint}?)" if hint else ""
        raise RobotError(
            f"robot.urdf: example-robot-data has no robot {name!r}{tip}; short names: "
            f"{', '.join(ROBOTS)}; or give a path under {str(robots)!r}"
        )
    return urdf, robots.parents[1]

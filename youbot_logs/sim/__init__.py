"""Simulation: scenes, ground truth and the pybullet world (the TRS house: ``sim/scene.py``).

``youbot_logs.sim.scenes``, ``.groundtruth``, ``.floorplan``, ``.procedural``, ``.kinematics`` and
``.sensors`` are numpy-only; ``youbot_logs.sim.world`` is the project's only pybullet importer.
Importing this package does not import pybullet: :class:`World` is loaded on first access.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from youbot_logs.control.kinematics import DriveResult
from youbot_logs.sim.groundtruth import ground_truth, reachable_free
from youbot_logs.sim.scenes import Scene, house_scene, load_scene
from youbot_logs.sim.sensors import Scan

if TYPE_CHECKING:
    from youbot_logs.sim.world import World


def pybullet_version() -> str:
    """The installed pybullet distribution's version (without importing pybullet)."""
    from importlib import metadata

    try:
        return metadata.version("pybullet")
    except metadata.PackageNotFoundError:
        return "unknown"


def __getattr__(name: str) -> Any:
    if name == "World":
        from youbot_logs.sim.world import World

        return World
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DriveResult",
    "Scan",
    "Scene",
    "World",
    "ground_truth",
    "house_scene",
    "load_scene",
    "pybullet_version",
    "reachable_free",
]

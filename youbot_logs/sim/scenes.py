"""Scenes by name: :func:`load_scene`, and (re-exported from :mod:`youbot_logs.sim.scene`) the
:class:`Scene` record itself: the obstacles of a world as plain data, independent of the simulator.

A :class:`Scene` is what :class:`~youbot_logs.sim.world.World` builds its pybullet world from (in
the order stored here, so two worlds built from equal scenes are identical) and what
:func:`~youbot_logs.sim.groundtruth.ground_truth` rasterizes. It serializes to JSON exactly
(:meth:`Scene.to_json` / :meth:`Scene.from_json`); the recorder attaches that JSON to the log, so a
replay never needs the original floor plan.

:func:`load_scene` turns one string into a scene:

* ``house`` — the TRS house (:func:`youbot_logs.sim.scene.house_scene`);
* ``PATH.yaml`` / ``PATH.yml`` — a ROS ``map_server`` floor plan (see
  :mod:`youbot_logs.sim.floorplan`);
* ``random:N`` — a procedurally generated house seeded by ``N`` (see
  :mod:`youbot_logs.sim.procedural`);
* ``office:N``, ``maze:N``, ``warehouse:N`` — the scene families exploration is measured on
  (see :mod:`youbot_logs.sim.families`);
* ``PATH.json`` — a scene file written by :meth:`Scene.to_json` (e.g. a log's attachment).

Importing this module does not import pybullet.
"""

from __future__ import annotations

import difflib
from pathlib import Path

from youbot_logs.errors import SceneError
from youbot_logs.sim.scene import (
    HOUSE_START,
    SCENE_FORMAT,
    SCENE_VERSION,
    TABLE_HEIGHT,
    TABLE_RADIUS,
    WALL_HEIGHT,
    WALL_THICKNESS,
    Bounds,
    Box,
    Cylinder,
    Pose,
    Scene,
    house_scene,
    obstacle_bounds,
)
from youbot_logs.sim.scene import one_line as _one_line

_KINDS = ("house", "random:N", "office:N", "maze:N", "warehouse:N", "PATH.yaml", "PATH.json")
_FAMILIES = ("office", "maze", "warehouse")


def load_scene(spec: str) -> Scene:
    """The scene named by one string: ``house``, ``random:N``, ``office:N``, ``maze:N``,
    ``warehouse:N``, ``PATH.yaml`` or ``PATH.json``."""
    text = spec.strip()
    if text == "house":
        return house_scene()
    family, sep, number = text.partition(":")
    if sep and family in _FAMILIES:
        if not number.isdigit():
            raise SceneError(
                f"scene {spec!r}: {family} scenes need a non-negative integer, e.g. {family}:3"
            )
        from youbot_logs.sim.families import family_scene

        return family_scene(family, int(number))
    if text.startswith("random"):
        _, sep, seed_text = text.partition(":")
        try:
            seed = int(seed_text) if sep else -1
        except ValueError:
            seed = -1
        if seed < 0:
            raise SceneError(
                f"scene {spec!r}: random scenes need a non-negative integer seed, e.g. random:3"
            )
        from youbot_logs.sim.procedural import random_scene

        return random_scene(seed)
    suffix = Path(text).suffix.lower()
    if suffix in (".yaml", ".yml"):
        from youbot_logs.sim.floorplan import load_floorplan

        return load_floorplan(Path(text))
    if suffix == ".json":
        path = Path(text)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise SceneError(f"{path}: cannot read scene file ({_one_line(exc)})") from None
        return Scene.from_json(data, source=str(path))
    match = difflib.get_close_matches(
        text, ["house", "random:", *(f + ":" for f in _FAMILIES)], n=1, cutoff=0.5
    )
    hint = f"did you mean {match[0]!r}? " if match else ""
    raise SceneError(f"unknown scene {spec!r} ({hint}expected one of: {', '.join(_KINDS)})")


__all__ = [
    "HOUSE_START",
    "SCENE_FORMAT",
    "SCENE_VERSION",
    "TABLE_HEIGHT",
    "TABLE_RADIUS",
    "WALL_HEIGHT",
    "WALL_THICKNESS",
    "Bounds",
    "Box",
    "Cylinder",
    "Pose",
    "Scene",
    "house_scene",
    "load_scene",
    "obstacle_bounds",
]

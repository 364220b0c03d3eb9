"""``record_session``: one recording from plain values (what ``youbot-logs record`` runs).

The configuration is built the way the command builds it (:func:`resolve_config`: the defaults,
a preset, a TOML file, a strategy, ``key=value`` overrides); the scene is named as on the command
line (``house``, ``PLAN.yaml``, ``office:3``, ...). The log is written in place, not renamed into
place: a killed recording stays on disk under its name, for ``recover``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from youbot_logs import config as configmod
from youbot_logs import stack
from youbot_logs.config import Config
from youbot_logs.errors import ConfigError, OutputError
from youbot_logs.outputs import Output, check_outputs
from youbot_logs.presets import apply_preset
from youbot_logs.recorder.session import Progress, Session, SessionSummary, make_behaviour
from youbot_logs.sim.scenes import Scene, load_scene


def resolve_config(
    preset: str | None = None,
    config_file: str | None = None,
    strategy: str | None = None,
    overrides: Sequence[str] = (),
    world: str | None = None,
) -> configmod.Config:
    """Defaults, then ``preset``, then ``config_file``, then ``strategy`` and ``world``, then
    ``overrides``. The preset's values are those for the session's scanner and world, which the
    other sources decide (:func:`~youbot_logs.presets.preset_values`)."""

    def resolved(cfg: configmod.Config) -> configmod.Config:
        if config_file:
            cfg = configmod.load(config_file, base=cfg)
        if strategy is not None:
            cfg = cfg.with_values({"explore.strategy": strategy}, source="--strategy")
        if world is not None:
            cfg = cfg.with_values({"world.profile": world}, source="--world")
        return cfg.with_overrides(list(overrides))

    session = resolved(configmod.Config())
    if not preset:
        return session
    return resolved(apply_preset(configmod.Config(), preset, session))


def parse_start(text: str, scene: Scene | None = None) -> tuple[float, float, float]:
    """``X,Y,YAW`` (metres, metres, radians), finite, and inside ``scene``'s bounds if given."""
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--start {text!r}: expected X,Y,YAW, e.g. --start -2,-5,-1.57") from None
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise ConfigError(f"--start {text!r}: X, Y and YAW must be finite numbers")
    if scene is not None:
        x0, y0, x1, y1 = scene.bounds
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise ConfigError(
                f"--start {text!r}: ({x:g}, {y:g}) lies outside scene {scene.name!r}, which spans "
                f"x {x0:g}..{x1:g} m, y {y0:g}..{y1:g} m"
            )
    return (x, y, yaw)


def warm_up(cfg: Config) -> None:
    """Run the behaviour's first decisions on :func:`youbot_logs.stack.warm_up_grid`: target
    choice (``cfg.explore.strategy``), a plan, the controller, the safety layer and the blocked
    check, so numba compiles (or loads) every kernel a session uses before it starts."""
    grid = stack.warm_up(cfg)  # the map, and a plan with cfg.planner.kind
    behaviour: Any = make_behaviour(cfg, seed=0)
    obstacles = np.array([[3.5, 0.0], [0.0, 3.5], [-3.5, 0.0]])
    for _ in range(2):
        behaviour.step(grid, (0.0, 0.0, 0.0), True, obstacles)


def prepare_session(
    output: str | Path,
    cfg: configmod.Config,
    *,
    scene: str = "house",
    seed: int = 0,
    duration: float = 300.0,
    until_coverage: float | None = None,
    start: str | None = None,
    preset: str | None = None,
    progress: Callable[[Progress], None] | None = None,
    stop_requested: Callable[[], bool] | None = None,
) -> Session:
    """The :class:`Session` that :func:`record_session` runs (checked, not started)."""
    loaded: Scene = load_scene(scene)
    if start:
        loaded = dataclasses.replace(loaded, start=parse_start(start, loaded))
    return Session(
        scene=loaded,
        cfg=cfg,
        out_path=Path(output),
        seed=seed,
        duration=duration,
        until_coverage=until_coverage,
        scene_spec=scene,
        preset=preset or "",
        progress=progress,
        stop_requested=stop_requested or (lambda: False),
    )


def record_session(
    output: str | Path,
    cfg: configmod.Config | None = None,
    *,
    scene: str = "house",
    seed: int = 0,
    duration: float = 300.0,
    until_coverage: float | None = None,
    start: str | None = None,
    preset: str | None = None,
    progress: Callable[[Progress], None] | None = None,
    stop_requested: Callable[[], bool] | None = None,
    force: bool = False,
) -> SessionSummary:
    """Record one session into ``output`` and return its summary.

    ``cfg`` defaults to ``resolve_config(preset)``; everything else as on the command line.
    As ``record`` without ``--force``, an existing ``output`` is an :class:`OutputError`
    unless ``force`` is true; its folder must exist.
    """
    out = Path(output)
    if not force and (out.exists() or out.is_symlink()):
        raise OutputError(f"{out}: already exists (pass force=True to replace it)")
    check_outputs([Output(out)], force=True)
    if cfg is None:
        cfg = resolve_config(preset)
    session = prepare_session(
        output,
        cfg,
        scene=scene,
        seed=seed,
        duration=duration,
        until_coverage=until_coverage,
        start=start,
        preset=preset,
        progress=progress,
        stop_requested=stop_requested,
    )
    warm_up(cfg)
    return session.run()


__all__ = ["parse_start", "prepare_session", "record_session", "resolve_config", "warm_up"]

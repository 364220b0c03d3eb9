"""The pybullet world: a kinematic youBot, a Hokuyo and an exact GPS in a static scene.

The only module of the project that imports pybullet. A :class:`World` owns two DIRECT clients
(``physicsClientId`` is passed to every call; the global default client is never used), both
built from a :class:`~youbot_logs.sim.scenes.Scene` in a fixed order (scene boxes, then
cylinders, then the robot), so worlds built from equal scenes are bit-identical across processes:

* the **contact client** holds the obstacles as primitives (boxes, cylinders) and the youBot
  (``data/youbot.urdf``). The base is moved kinematically: :meth:`World.drive` limits the
  commanded body twist (``cfg.robot``), integrates it over ``cfg.sim.dt`` (exact SE(2) arc) and
  checks the new pose (reset pose, ``performCollisionDetection``, ``getContactPoints``; the base
  has a mass, because pybullet reports no contacts between a mass-0 body and static ones). A move
  that would penetrate an obstacle is rejected: the pose stays, the velocity drops to zero and the
  result says ``collided``. The simulation is never stepped, so nothing sinks or drifts.
* the **ray client** holds the same obstacles as closed triangle meshes and nothing else: one
  ``rayTestBatch`` per scan from the base centre in the scan plane. Bullet ray-casts a triangle
  mesh exactly (a box face to the last bit; a cylinder as a 128-sided inscribed prism, within
  0.3 mm) and faster than its primitives, and the robot is not in that client, so it is never hit.
* **GPS**: the exact pose, plus optional Gaussian noise.
"""

from __future__ import annotations

import contextlib
import math
import os
import weakref
from collections.abc import Callable, Iterator
from importlib import resources
from itertools import chain
from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs import pmath
from youbot_logs.config import Config, GpsConfig
from youbot_logs.control.kinematics import DriveResult, Pose, Twist, limit_twist, substeps
from youbot_logs.control.kinematics import trs_to_twist as _trs_to_twist
from youbot_logs.errors import InputError, SceneError
from youbot_logs.frames import wrap_angle, yaw_to_quaternion
from youbot_logs.sim.geometry import obstacle_meshes
from youbot_logs.sim.noise import dropouts, profile
from youbot_logs.sim.scenes import Scene
from youbot_logs.sim.sensors import Scan, gps_noise, make_scan, range_noise, scan_angles


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence the C-level stderr (pybullet prints its build time when imported)."""
    try:
        saved = os.dup(2)
    except OSError:  # pragma: no cover - no stderr at all
        yield
        return
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)


with _quiet_stderr():
    import pybullet as p

BASE_LENGTH = 0.57
BASE_WIDTH = 0.36
BASE_HEIGHT = 0.10
BASE_Z = 0.096
"""Height of the base centre above the floor (the URDF's link origin), m."""
BASE_MASS = 20.0
RAY_THREADS = 1
"""Default threads of ``rayTestBatch``. Rays are independent, so results never depend on it; a
second thread saves 0-30 % of the ray time on an idle 2-core machine and loses when the cores
are busy (bench/sim.py), so one thread is the default."""
URDF_NAME = "youbot.urdf"


def urdf_path() -> str:
    """Path of the project's youBot URDF (package data)."""
    return str(resources.files("youbot_logs.sim").joinpath("data", URDF_NAME))


class World:
    """A simulated youBot in ``scene``; call :meth:`close` (or use ``with``) when done.

    ``noise_rng`` feeds the sensor and GPS noise when ``cfg`` turns them on (both off by
    default); :meth:`scan` and :meth:`gps` also take a generator per call. ``ray_threads`` is
    the scan's ``rayTestBatch`` thread count: rays are independent, so it changes the speed,
    never a result.
    """

    def __init__(
        self,
        scene: Scene,
        cfg: Config | None = None,
        noise_rng: np.random.Generator | None = None,
        *,
        ray_threads: int = RAY_THREADS,
    ) -> None:
        self.scene = scene
        self.ray_threads = int(ray_threads)
        """``numThreads`` of the scan's ``rayTestBatch`` (never changes a result, only speed)."""
        self.cfg = Config() if cfg is None else cfg
        self.noise_rng = noise_rng
        self.profile = profile(self.cfg.world.profile)
        """The world profile (:mod:`youbot_logs.sim.noise`): its range noise and dropouts are
        drawn from ``noise_rng``, its fix from the generator :meth:`fix` is given."""
        self.dt = float(self.cfg.sim.dt)
        self.steps = 0
        """Control periods elapsed (``drive`` calls); sim time is ``steps * dt``."""
        sensor = self.cfg.sensor
        self._angles = scan_angles(sensor)
        self._sin, self._cos = pmath.sincos_array(self._angles)
        self._range = float(sensor.range_m)
        self._height = float(sensor.height_m)
        self._starts = np.full((self._angles.size, 3), self._height, dtype=np.float64)
        self._ends = self._starts.copy()
        self._pose: Pose = (
            float(scene.start[0]),
            float(scene.start[1]),
            wrap_angle(float(scene.start[2])),
        )
        self._twist: Twist = (0.0, 0.0, 0.0)
        self._cid = -1
        self._ray_cid = -1
        self._clients: list[int] = []
        self._finalizer = weakref.finalize(self, _disconnect, self._clients)
        try:
            self._cid = _connect(self._clients)
            self._ray_cid = _connect(self._clients)
            self.obstacle_ids = self._build_colliders()
            """Contact-client bodies of the scene's boxes, then cylinders."""
            self.robot_id = self._build_robot()
            self.mesh_ids = self._build_meshes()
            """Ray-client bodies of the scene's boxes, then cylinders."""
        except BaseException:
            self.close()
            raise
        self._obstacles = frozenset(self.obstacle_ids)
        if self._collides(self._pose):
            self.close()
            raise SceneError(f"scene {scene.name!r}: the start pose {scene.start} collides")

    # -- lifecycle -----------------------------------------------------------------------------

    @property
    def client_id(self) -> int:
        """The contact client (obstacle primitives and the robot), for read-only inspection."""
        return self._cid

    @property
    def ray_client_id(self) -> int:
        """The ray client (obstacle meshes only), for read-only inspection."""
        return self._ray_cid

    @property
    def closed(self) -> bool:
        return not self._finalizer.alive

    def close(self) -> None:
        """Disconnect both pybullet clients (idempotent)."""
        self._finalizer()

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- state ---------------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Sim time, s: ``steps * dt``."""
        return self.steps * self.dt

    def pose(self) -> Pose:
        """The exact pose ``(x, y, yaw)`` (world frame, REP-103, yaw in ``[-pi, pi)``)."""
        return self._pose

    def velocity(self) -> Twist:
        """The current body twist ``(forward, lateral, yaw_rate)``."""
        return self._twist

    def gps(self, rng: np.random.Generator | None = None) -> Pose:
        """The GPS reading: the exact pose, plus noise when ``cfg.gps`` asks for it.

        Noise comes from ``rng`` if given, else the world's ``noise_rng`` (three normal draws
        per reading).
        """
        g = self.cfg.gps
        if g.noise_xy == 0.0 and g.noise_yaw == 0.0:
            return self._pose
        return gps_noise(self._pose, g, self._rng(rng, "gps.noise_xy / gps.noise_yaw"))

    def fix(self, rng: np.random.Generator | None = None) -> Pose:
        """The absolute fix of the world profile: :meth:`gps` in the ideal world, else the
        exact pose plus the profile's fix noise (three normal draws)."""
        prof = self.profile
        if prof.ideal:
            return self.gps(rng)
        noise = GpsConfig(noise_xy=prof.fix_xy_m, noise_yaw=prof.fix_yaw_rad)
        return gps_noise(self._pose, noise, self._rng(rng, "world.profile's fix"))

    @property
    def noisy_scans(self) -> bool:
        """Whether a scan draws from the noise generator (range noise or dropouts)."""
        prof = self.profile
        return bool(self.cfg.sensor.noise) or prof.range_noise > 0.0 or prof.dropout > 0.0

    def set_pose(self, pose: tuple[float, float, float]) -> bool:
        """Teleport the base to ``pose`` (velocity zeroed) if it is collision-free there.

        Returns False and leaves the pose unchanged when the base would collide.
        """
        x, y, yaw = (float(v) for v in pose)
        _check_finite((x, y, yaw), "set_pose")
        target = (x, y, wrap_angle(yaw))
        if self._collides(target):
            self._place(self._pose)
            return False
        self._pose = target
        self._twist = (0.0, 0.0, 0.0)
        return True

    def restore(self, pose: Pose, twist: Twist, steps: int) -> None:
        """Put the base back where a checkpoint says it was: pose, twist and the control periods
        elapsed (no collision check: the pose was the simulator's own)."""
        x, y, yaw = (float(v) for v in pose)
        tw = (float(twist[0]), float(twist[1]), float(twist[2]))
        _check_finite((x, y, yaw, *tw), "restore")
        if int(steps) < 0:
            raise InputError(f"restore: steps = {steps} must not be negative")
        self._pose = (x, y, yaw)
        self._twist = tw
        self.steps = int(steps)
        self._place(self._pose)

    def in_collision(self, pose: tuple[float, float, float] | None = None) -> bool:
        """Whether the base at ``pose`` (default: the current pose) penetrates an obstacle."""
        if pose is None:
            target = self._pose
        else:
            target = (float(pose[0]), float(pose[1]), float(pose[2]))
            _check_finite(target, "in_collision")
        hit = self._collides(target)
        self._place(self._pose)
        return hit

    # -- actuation -----------------------------------------------------------------------------

    def drive(self, forward: float, lateral: float, yaw_rate: float) -> DriveResult:
        """One control period with a body twist command (REP-103 body axes, m/s and rad/s).

        The twist is limited (``cfg.robot``: speed, yaw rate, accelerations), integrated over
        ``dt`` and collision-checked; a colliding move is rejected (pose unchanged, velocity
        zeroed, ``collided`` True).
        """
        command = (float(forward), float(lateral), float(yaw_rate))
        _check_finite(command, "drive")
        twist = limit_twist(command, self._twist, self.cfg.robot, self.dt)
        self.steps += 1
        start = self._pose
        pose = start
        for pose in substeps(start, twist, self.dt):
            if self._collides(pose):
                self._place(start)
                self._twist = (0.0, 0.0, 0.0)
                return DriveResult(collided=True, pose=start, velocity=self._twist)
        self._pose = pose
        self._twist = twist
        return DriveResult(collided=False, pose=pose, velocity=twist)

    def youbot_drive(self, forwBackVel: float, leftRightVel: float, rotVel: float) -> DriveResult:
        """TRS-compatible drive call with the original V-REP signs.

        Same as ``drive(forward=-forwBackVel, lateral=-leftRightVel, yaw_rate=-rotVel)``: in
        V-REP the youBot's forward axis is its local -y and the motors are reversed, so
        ``forwBackVel < 0`` drives forward, ``leftRightVel > 0`` drives to the right and
        ``rotVel > 0`` turns clockwise. Units: m/s and rad/s.
        """
        return self.drive(*_trs_to_twist(forwBackVel, leftRightVel, rotVel))

    # -- sensing -------------------------------------------------------------------------------

    def scan(self, rng: np.random.Generator | None = None, pose: Pose | None = None) -> Scan:
        """One Hokuyo scan from the current pose, or from ``pose`` (one ``rayTestBatch``).

        Range noise (``cfg.sensor.noise``) comes from ``rng`` if given, else ``noise_rng``.
        """
        x, y, yaw = self._pose if pose is None else pose
        r = self._range
        s, c = pmath.sincos(yaw)
        # Directions rotated by yaw from the precomputed cos / sin of the ray angles.
        dx = c * self._cos - s * self._sin
        dy = s * self._cos + c * self._sin
        starts, ends = self._starts, self._ends  # rayTestBatch copies them: reused
        starts[:, 0] = x
        starts[:, 1] = y
        np.add(x, r * dx, out=ends[:, 0])
        np.add(y, r * dy, out=ends[:, 1])
        hits = p.rayTestBatch(
            starts, ends, numThreads=self.ray_threads, physicsClientId=self._ray_cid
        )
        # one pass over pybullet's tuples: the hit fraction, or -1 for a ray that hit nothing
        fraction = np.array([h[2] if h[0] >= 0 else -1.0 for h in hits], dtype=np.float64)
        ranges = np.where(fraction >= 0.0, fraction * r, np.inf)
        prof = self.profile
        if self.cfg.sensor.noise:
            ranges = range_noise(ranges, r, self._rng(rng, "sensor.noise"))
        elif prof.range_noise > 0.0 or prof.dropout > 0.0:
            gen = self._rng(rng, "world.profile")
            if prof.range_noise > 0.0:
                ranges = range_noise(ranges, r, gen, prof.range_noise)
            cos_inc = _incidence(hits, dx, dy) if prof.dropout_oblique > 0.0 else None
            ranges = dropouts(ranges, cos_inc, prof, gen)
        return make_scan(ranges, self._angles, self._cos, self._sin, r)

    def cast_rays(
        self, starts: NDArray[np.float64], ends: NDArray[np.float64], threads: int = RAY_THREADS
    ) -> Any:
        """``rayTestBatch`` of arbitrary rays (N, 3) against the obstacle meshes.

        For diagnostics, tests and benchmarks; returns pybullet's tuples
        ``(body, link, fraction, position, normal)``.
        """
        return p.rayTestBatch(
            np.asarray(starts, dtype=np.float64),
            np.asarray(ends, dtype=np.float64),
            numThreads=threads,
            physicsClientId=self._ray_cid,
        )

    # -- internals -----------------------------------------------------------------------------

    def _rng(self, rng: np.random.Generator | None, what: str) -> np.random.Generator:
        chosen = rng if rng is not None else self.noise_rng
        if chosen is None:
            raise ValueError(f"{what} is on but no noise generator was given to the World")
        return chosen

    def _build_colliders(self) -> tuple[int, ...]:
        cid = self._cid
        ids: list[int] = []
        for cx, cy, sx, sy, height in self.scene.boxes:
            shape = p.createCollisionShape(
                p.GEOM_BOX, halfExtents=[sx / 2.0, sy / 2.0, height / 2.0], physicsClientId=cid
            )
            ids.append(_static_body(cid, shape, [cx, cy, height / 2.0]))
        for cx, cy, radius, height in self.scene.cylinders:
            shape = p.createCollisionShape(
                p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=cid
            )
            ids.append(_static_body(cid, shape, [cx, cy, height / 2.0]))
        return tuple(ids)

    def _build_meshes(self) -> tuple[int, ...]:
        cid = self._ray_cid
        ids: list[int] = []
        for verts, faces, (x, y) in obstacle_meshes(self.scene.boxes, self.scene.cylinders):
            shape = p.createCollisionShape(
                p.GEOM_MESH,
                vertices=verts.tolist(),
                indices=faces.reshape(-1).tolist(),
                physicsClientId=cid,
            )
            ids.append(_static_body(cid, shape, [x, y, 0.0]))
        return tuple(ids)

    def _build_robot(self) -> int:
        cid = self._cid
        x, y, yaw = self._pose
        robot = self.cfg.robot
        if robot.length == BASE_LENGTH and robot.width == BASE_WIDTH:
            body = p.loadURDF(
                urdf_path(),
                basePosition=[x, y, BASE_Z],
                baseOrientation=yaw_to_quaternion(yaw),
                useFixedBase=False,
                physicsClientId=cid,
            )
        else:
            # robot.length / robot.width differ from the URDF's: the same box, from the config.
            shape = p.createCollisionShape(
                p.GEOM_BOX,
                halfExtents=[robot.length / 2.0, robot.width / 2.0, BASE_HEIGHT / 2.0],
                physicsClientId=cid,
            )
            body = p.createMultiBody(
                baseMass=BASE_MASS,
                baseCollisionShapeIndex=shape,
                basePosition=[x, y, BASE_Z],
                baseOrientation=yaw_to_quaternion(yaw),
                physicsClientId=cid,
            )
        if body < 0:
            raise RuntimeError(f"pybullet: cannot load the youBot ({urdf_path()})")
        return int(body)

    def _place(self, pose: Pose) -> None:
        p.resetBasePositionAndOrientation(
            self.robot_id,
            [pose[0], pose[1], BASE_Z],
            yaw_to_quaternion(pose[2]),
            physicsClientId=self._cid,
        )

    def _collides(self, pose: Pose) -> bool:
        """Place the base at ``pose``; whether it penetrates an obstacle there."""
        self._place(pose)
        cid = self._cid
        robot = self.robot_id
        p.performCollisionDetection(physicsClientId=cid)
        for c in p.getContactPoints(bodyA=robot, physicsClientId=cid):
            other = c[2] if c[1] == robot else c[1]
            if other in self._obstacles and c[8] < 0.0:
                return True
        return False


def _incidence(
    hits: Any, dx: NDArray[np.float64], dy: NDArray[np.float64]
) -> Callable[[NDArray[np.intp]], NDArray[np.float64]]:
    """|cos| of the incidence angle of rays ``idx`` (directions ``dx``, ``dy``) on their
    surfaces, from ``rayTestBatch``'s hit normals ``hits``: read for those rays only."""

    def at(idx: NDArray[np.intp]) -> NDArray[np.float64]:
        nrm = np.fromiter(
            chain.from_iterable(hits[i][4][:2] for i in idx.tolist()), np.float64, 2 * idx.size
        ).reshape(-1, 2)
        out: NDArray[np.float64] = np.abs(dx[idx] * nrm[:, 0] + dy[idx] * nrm[:, 1])
        return out

    return at


def _connect(clients: list[int]) -> int:
    cid = int(p.connect(p.DIRECT))
    if cid < 0:
        raise RuntimeError("pybullet: cannot open a DIRECT physics client")
    clients.append(cid)
    return cid


def _static_body(cid: int, shape: int, position: list[float]) -> int:
    if shape < 0:
        raise RuntimeError("pybullet: cannot create an obstacle shape")
    return int(
        p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=shape,
            basePosition=position,
            physicsClientId=cid,
        )
    )


def _disconnect(clients: list[int]) -> None:
    while clients:
        cid = clients.pop()
        with contextlib.suppress(Exception):
            p.disconnect(physicsClientId=cid)


def _check_finite(values: tuple[float, ...], where: str) -> None:
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"{where}: non-finite value in {values}")


__all__ = ["BASE_Z", "RAY_THREADS", "DriveResult", "Scan", "World", "urdf_path"]

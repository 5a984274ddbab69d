"""pybullet backend: N independent DIRECT-mode physics clients running the same fixed-base robot.

Each env copy gets its own client (so copies never interact), loaded from the vendored URDFs under
``bcirl_cli/assets``. An env step sends one joint-motor command per client
(``setJointMotorControlArray``: VELOCITY_CONTROL for Fetch, POSITION_CONTROL for TriFinger), runs a
fixed number of physics substeps with gravity on, then reads joint angles (``getJointStates``)
and link frames (``getLinkStates`` with forward kinematics) back. Joints that the task keeps
still (Fetch's torso lift) are held by a stiff position motor at their locked value.

This is slow next to the torch kinematic model (one Python loop over clients per step) and meant
for checking that behaviour carries over to real rigid-body dynamics, and for rendering.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet as pb

PHYSICS_HZ = 240.0  # pybullet's default internal step (1/240 s)


@dataclass(frozen=True)
class Camera:
    """A look-at camera for ``render`` (pybullet's yaw/pitch/distance convention, degrees)."""

    target: tuple[float, float, float]
    distance: float
    yaw: float
    pitch: float
    width: int = 320
    height: int = 240
    fov: float = 50.0


@dataclass(frozen=True)
class RobotSpec:
    """What a backend needs to know about a robot and how it is driven."""

    urdf: Path
    joints: tuple[str, ...]  # controlled joints, in action/state order
    tips: tuple[str, ...]  # links whose frame origins are read back
    control: str  # "velocity" or "position"
    dt: float  # seconds per env step
    forces: tuple[float, ...]  # max motor force/torque per controlled joint
    locked: dict[str, float] = field(default_factory=dict)  # joints held at a fixed value
    position_gain: float = 1.0  # POSITION_CONTROL gains (ignored for velocity control)
    velocity_gain: float = 1.0
    camera: Camera = Camera(target=(0.0, 0.0, 0.0), distance=1.0, yaw=45.0, pitch=-30.0)

    @property
    def substeps(self) -> int:
        return max(1, round(self.dt * PHYSICS_HZ))


class BulletRobots:
    """``n`` copies of one robot, each in its own pybullet DIRECT client."""

    def __init__(self, spec: RobotSpec, n: int) -> None:
        if spec.control not in ("velocity", "position"):
            raise ValueError(f"unknown control mode {spec.control!r}")
        self.spec, self.n = spec, n
        self.clients: list[int] = []  # pybullet physics client ids (one robot body each)
        self.robots: list[int] = []
        self._markers: list[int] = []
        self._floor: int | None = None
        for _ in range(n):
            c = pb.connect(pb.DIRECT)
            self.clients.append(c)
            pb.setGravity(0, 0, -9.81, physicsClientId=c)
            pb.setTimeStep(spec.dt / spec.substeps, physicsClientId=c)
            flags = pb.URDF_USE_INERTIA_FROM_FILE
            self.robots.append(pb.loadURDF(str(spec.urdf), useFixedBase=True, flags=flags, physicsClientId=c))
        c, rid = self.clients[0], self.robots[0]
        info = [pb.getJointInfo(rid, i, physicsClientId=c) for i in range(pb.getNumJoints(rid, physicsClientId=c))]
        joint_ids = {j[1].decode(): j[0] for j in info}
        link_ids = {j[12].decode(): j[0] for j in info}
        missing = [j for j in (*spec.joints, *spec.locked) if j not in joint_ids]
        missing += [t for t in spec.tips if t not in link_ids]
        if missing:
            raise ValueError(f"{spec.urdf.name}: no joint/link named {', '.join(missing)}")
        self.joint_ids = [joint_ids[j] for j in spec.joints]
        self.locked_ids = [joint_ids[j] for j in spec.locked]
        self.tip_ids = [link_ids[t] for t in spec.tips]
        for c, rid in zip(self.clients, self.robots):
            for j in range(len(info)):  # switch off pybullet's default joint-friction motors
                pb.setJointMotorControl2(rid, j, pb.VELOCITY_CONTROL, force=0.0, physicsClientId=c)
            for jid, value in zip(self.locked_ids, spec.locked.values()):
                pb.resetJointState(rid, jid, value, physicsClientId=c)
                pb.setJointMotorControl2(
                    rid, jid, pb.POSITION_CONTROL, targetPosition=value, force=1e5, physicsClientId=c
                )

    # -- state ----------------------------------------------------------------------------------
    def reset(self, q: np.ndarray) -> None:
        """Teleport every copy to joint angles ``q`` (n, dof) at rest, motors holding still."""
        q = np.asarray(q, dtype=float).reshape(self.n, len(self.joint_ids))
        for i, (c, rid) in enumerate(zip(self.clients, self.robots)):
            for jid, value in zip(self.joint_ids, q[i]):
                pb.resetJointState(rid, jid, float(value), 0.0, physicsClientId=c)
            hold = q[i] if self.spec.control == "position" else np.zeros(len(self.joint_ids))
            self._command(c, rid, hold)

    def step(self, command: np.ndarray) -> None:
        """Hold ``command`` (n, dof), joint velocities (rad/s) or position targets (rad), for one env step."""
        command = np.asarray(command, dtype=float).reshape(self.n, len(self.joint_ids))
        for i, (c, rid) in enumerate(zip(self.clients, self.robots)):
            self._command(c, rid, command[i])
            for _ in range(self.spec.substeps):
                pb.stepSimulation(physicsClientId=c)

    def _command(self, c: int, rid: int, values: np.ndarray) -> None:
        s, k = self.spec, len(self.joint_ids)
        if s.control == "velocity":
            kw = {"targetVelocities": values.tolist()}
            mode = pb.VELOCITY_CONTROL
        else:
            kw = {
                "targetPositions": values.tolist(),
                "targetVelocities": [0.0] * k,
                "positionGains": [s.position_gain] * k,
                "velocityGains": [s.velocity_gain] * k,
            }
            mode = pb.POSITION_CONTROL
        pb.setJointMotorControlArray(rid, self.joint_ids, mode, forces=list(s.forces), physicsClientId=c, **kw)

    def joint_positions(self) -> np.ndarray:
        """(n, dof) joint angles read from the simulators."""
        return np.array(
            [
                [js[0] for js in pb.getJointStates(rid, self.joint_ids, physicsClientId=c)]
                for c, rid in zip(self.clients, self.robots)
            ]
        )

    def tip_positions(self) -> np.ndarray:
        """(n, len(tips), 3) world positions of the tip link frames (URDF link origins, not COMs)."""
        out = np.empty((self.n, len(self.tip_ids), 3))
        for i, (c, rid) in enumerate(zip(self.clients, self.robots)):
            states = pb.getLinkStates(rid, self.tip_ids, computeForwardKinematics=True, physicsClientId=c)
            out[i] = [s[4] for s in states]
        return out

    # -- rendering ------------------------------------------------------------------------------
    def set_markers(self, positions: np.ndarray, radius: float = 0.02, rgba=(0.9, 0.15, 0.1, 0.8)) -> None:
        """Show (or move) visual-only spheres at ``positions`` (k, 3) in the first client."""
        c = self.clients[0]
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        while len(self._markers) < len(positions):
            shape = pb.createVisualShape(pb.GEOM_SPHERE, radius=radius, rgbaColor=list(rgba), physicsClientId=c)
            body = pb.createMultiBody(
                baseMass=0, baseVisualShapeIndex=shape, baseCollisionShapeIndex=-1, physicsClientId=c
            )
            self._markers.append(body)
        for body, pos in zip(self._markers, positions):
            pb.resetBasePositionAndOrientation(body, pos.tolist(), [0, 0, 0, 1], physicsClientId=c)

    def render(self, floor_z: float = 0.0) -> np.ndarray:
        """An RGB frame (H, W, 3) uint8 of the first copy (TinyRenderer, works in DIRECT mode)."""
        c, cam = self.clients[0], self.spec.camera
        if self._floor is None:  # a visual-only floor, so the frame has a horizon and shadows
            shape = pb.createVisualShape(
                pb.GEOM_BOX, halfExtents=[3, 3, 0.002], rgbaColor=[0.75, 0.78, 0.8, 1], physicsClientId=c
            )
            self._floor = pb.createMultiBody(
                baseMass=0,
                baseVisualShapeIndex=shape,
                baseCollisionShapeIndex=-1,
                basePosition=[0, 0, floor_z - 0.002],
                physicsClientId=c,
            )
        view = pb.computeViewMatrixFromYawPitchRoll(list(cam.target), cam.distance, cam.yaw, cam.pitch, 0.0, 2)
        proj = pb.computeProjectionMatrixFOV(cam.fov, cam.width / cam.height, 0.02, 20.0)
        _, _, rgba, _, _ = pb.getCameraImage(
            cam.width,
            cam.height,
            view,
            proj,
            renderer=pb.ER_TINY_RENDERER,
            shadow=1,
            lightDirection=[1, 1, 2],
            physicsClientId=c,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(cam.height, cam.width, 4)[:, :, :3].copy()

    def close(self) -> None:
        if pb is None:  # interpreter shutdown
            return
        for c in getattr(self, "clients", ()):
            try:
                pb.disconnect(physicsClientId=c)
            except pb.error:  # already gone
                pass
        self.clients = []

    def __del__(self) -> None:
        self.close()

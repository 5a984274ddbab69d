"""Batched forward kinematics of serial chains read from a URDF, in torch.

``parse_chain`` walks a URDF (``xml.etree``, no ROS tooling) from ``base_link`` to ``tip_link`` and
folds everything that does not move into constant transforms: fixed joints, and any joint the
caller locks at a given value (e.g. Fetch's torso lift). The movable joints must be revolute or
continuous. ``Chain.forward`` then maps joint angles ``q (N, dof)`` to tip positions ``(N, 3)`` in
the base frame with one small batched matmul per joint, so tens of thousands of configurations
cost a millisecond or two; ``Chain.jacobian`` gives the analytic positional Jacobian
``(N, 3, dof)`` (column i = axis_i x (tip - origin_i)).

URDF conventions used: a joint's ``origin`` (xyz, rpy = fixed-axis roll-pitch-yaw, i.e.
R = Rz(yaw) Ry(pitch) Rx(roll)) places the child frame in the parent frame at q = 0; the joint
then rotates the child frame about ``axis`` (expressed in the child/joint frame) by q.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from bcirl_cli.errors import BcirlError

MOVABLE = ("revolute", "continuous")


@dataclass(frozen=True)
class JointSpec:
    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float
    effort: float


def _floats(text: str | None, default: tuple[float, float, float]) -> tuple[float, float, float]:
    if text is None:
        return default
    x, y, z = (float(v) for v in text.split())  # a URDF vector: three numbers
    return x, y, z


def _link(joint: ET.Element, tag: str) -> str:
    """The link a URDF joint's ``<parent>`` or ``<child>`` names."""
    el = joint.find(tag)
    link = None if el is None else el.get("link")
    if link is None:
        raise ValueError(f"URDF joint {joint.get('name')!r} names no {tag} link")
    return link


def parse_joints(urdf_path: str | Path) -> dict[str, JointSpec]:
    """All joints of a URDF, keyed by the name of their child link."""
    root = ET.parse(urdf_path).getroot()
    joints: dict[str, JointSpec] = {}
    for j in root.iter("joint"):
        origin, axis, limit = j.find("origin"), j.find("axis"), j.find("limit")
        jtype = j.get("type", "fixed")
        lower, upper = -math.inf, math.inf
        velocity = effort = math.inf
        if limit is not None:
            velocity = float(limit.get("velocity", "inf"))
            effort = float(limit.get("effort", "inf"))
            if jtype != "continuous":
                lower = float(limit.get("lower", "-inf"))
                upper = float(limit.get("upper", "inf"))
        spec = JointSpec(
            name=j.get("name", ""),
            type=jtype,
            parent=_link(j, "parent"),
            child=_link(j, "child"),
            xyz=_floats(None if origin is None else origin.get("xyz"), (0.0, 0.0, 0.0)),
            rpy=_floats(None if origin is None else origin.get("rpy"), (0.0, 0.0, 0.0)),
            axis=_floats(None if axis is None else axis.get("xyz"), (1.0, 0.0, 0.0)),
            lower=lower,
            upper=upper,
            velocity=velocity,
            effort=effort,
        )
        joints[spec.child] = spec
    return joints


def rpy_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    k = _skew(axis)
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def _skew(a: np.ndarray) -> np.ndarray:
    x, y, z = a
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _homogeneous(rot: np.ndarray, trans: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = rot, trans
    return t


@dataclass
class Chain:
    """A serial chain: constant transform, then a rotation about ``axes[i]`` by q_i, repeated."""

    joint_names: list[str]
    origins: torch.Tensor  # (dof, 4, 4) constant transform before each movable joint (float64)
    axes: torch.Tensor  # (dof, 3) unit joint axes in the joint frame
    tip: torch.Tensor  # (4, 4) constant transform from the last joint frame to the tip
    lower: torch.Tensor  # (dof,) joint limits (-inf/inf for continuous joints)
    upper: torch.Tensor
    velocity: torch.Tensor  # (dof,) URDF velocity limits (rad/s)
    effort: torch.Tensor  # (dof,) URDF effort limits (N m)

    def __post_init__(self) -> None:
        k = torch.stack([torch.as_tensor(_skew(a.numpy())) for a in self.axes])  # (dof, 3, 3)
        o_r, o_t = self.origins[:, :3, :3], self.origins[:, :3, 3:]
        # R_i = R_{i-1} O_i (I + sin q K + (1 - cos q) K^2) and p_i = p_{i-1} + R_{i-1} o_i: one
        # constant right-hand side per joint, [O | O K | O K^2 | o | O axis] (dof, 3, 11), so a
        # joint costs one small gemm plus elementwise ops (batched 3x3 matmuls with a per-sample
        # right-hand side are an order of magnitude slower on CPU).
        self._rhs = torch.cat([o_r, o_r @ k, o_r @ k @ k, o_t, o_r @ self.axes[:, :, None]], dim=2)
        self._cache: dict[torch.dtype, tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = {}

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    def _consts(self, dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        if dtype not in self._cache:
            rhs = self._rhs.to(dtype)
            self._cache[dtype] = (rhs, rhs.transpose(1, 2).contiguous(), self.tip[:3, :].T.to(dtype).contiguous())
        return self._cache[dtype]

    def frames(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Joint origins (N, dof, 3), world joint axes (N, dof, 3), tip position (N, 3), tip rotation (N, 3, 3)."""
        return self._frames(q, tip_only=False)

    def _frames(self, q: torch.Tensor, *, tip_only: bool):
        if q.ndim != 2 or q.shape[1] != self.dof:
            raise ValueError(f"q must have shape (N, {self.dof}), got {tuple(q.shape)}")
        if not q.is_floating_point():
            q = q.float()
        rhs, rhs_t, tip_t = self._consts(q.dtype)  # (dof, 3, 11), (dof, 11, 3), (4, 3)
        # Batch-last layout: rot[i, j, :] is element (i, j) of every rotation, so each product is
        # a (11 x 3) @ (3 x N) gemm and the sums are contiguous vector ops.
        qt = q.T.contiguous()
        s, c1 = torch.sin(qt), 1 - torch.cos(qt)
        n = q.shape[0]
        pos = q.new_zeros(3, n)
        origins, world_axes = [], []
        rot = pos  # bound on the first joint (i == 0 reads rhs alone)
        for i in range(self.dof):
            prod = rhs[0][:, :, None].expand(3, 11, n) if i == 0 else rhs_t[i] @ rot  # (3, 11, N)
            pos = pos + prod[:, 9]
            if not tip_only:
                origins.append(pos)
                world_axes.append(prod[:, 10])
            rot = prod[:, 0:3] + s[i] * prod[:, 3:6] + c1[i] * prod[:, 6:9]  # (3, 3, N)
        end = tip_t @ rot  # (3, 4, N)
        tip = (pos + end[:, 3]).T
        if tip_only:
            return tip
        return (
            torch.stack(origins).permute(2, 0, 1),
            torch.stack(world_axes).permute(2, 0, 1),
            tip,
            end[:, :3].permute(2, 0, 1),
        )

    def forward(self, q: torch.Tensor) -> torch.Tensor:
        """Tip positions (N, 3) in the base frame for joint angles q (N, dof)."""
        return self._frames(q, tip_only=True)

    def jacobian(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(tip (N, 3), positional Jacobian d tip / d q (N, 3, dof))."""
        origins, axes, tip, _ = self.frames(q)
        jac = torch.linalg.cross(axes, tip[:, None, :] - origins, dim=-1)  # (N, dof, 3)
        return tip, jac.transpose(1, 2)

    def clamp(self, q: torch.Tensor) -> torch.Tensor:
        return torch.maximum(torch.minimum(q, self.upper.to(q.dtype)), self.lower.to(q.dtype))


def parse_chain(
    urdf_path: str | Path,
    base_link: str,
    tip_link: str,
    *,
    tip_offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
    locked: dict[str, float] | None = None,
) -> Chain:
    """The chain of joints from ``base_link`` to ``tip_link`` (plus ``tip_offset`` in the tip frame).

    ``locked`` maps joint names to fixed values (revolute: rad, prismatic: m); those joints become
    constant transforms. Any other non-fixed joint must be revolute or continuous.
    """
    locked = dict(locked or {})
    by_child = parse_joints(urdf_path)
    path: list[JointSpec] = []
    link = tip_link
    while link != base_link:
        if link not in by_child:
            raise BcirlError(f"{urdf_path}: no joint chain from {base_link!r} to {tip_link!r} (stuck at {link!r})")
        path.append(by_child[link])
        link = by_child[link].parent
    path.reverse()

    names, origins, axes, lo, hi, vel, eff = [], [], [], [], [], [], []
    pending = np.eye(4)  # constant transform accumulated since the last movable joint
    for j in path:
        pending = pending @ _homogeneous(rpy_matrix(j.rpy), np.array(j.xyz))
        axis = np.array(j.axis, dtype=float)
        axis = axis / (np.linalg.norm(axis) or 1.0)
        if j.type == "fixed":
            continue
        if j.name in locked:
            value = locked.pop(j.name)
            if j.type == "prismatic":
                motion = _homogeneous(np.eye(3), axis * value)
            elif j.type in MOVABLE:
                motion = _homogeneous(axis_angle_matrix(axis, value), np.zeros(3))
            else:
                raise BcirlError(f"{urdf_path}: cannot lock joint {j.name!r} of type {j.type!r}")
            pending = pending @ motion
            continue
        if j.type not in MOVABLE:
            raise BcirlError(f"{urdf_path}: joint {j.name!r} is {j.type!r}; lock it or use a revolute chain")
        names.append(j.name)
        origins.append(pending)
        axes.append(axis)
        lo.append(j.lower)
        hi.append(j.upper)
        vel.append(j.velocity)
        eff.append(j.effort)
        pending = np.eye(4)
    if locked:
        raise BcirlError(f"{urdf_path}: locked joints {sorted(locked)} are not on the chain to {tip_link!r}")
    if not names:
        raise BcirlError(f"{urdf_path}: no movable joints between {base_link!r} and {tip_link!r}")
    pending = pending @ _homogeneous(np.eye(3), np.array(tip_offset, dtype=float))
    f64 = torch.float64
    return Chain(
        joint_names=names,
        origins=torch.tensor(np.stack(origins), dtype=f64),
        axes=torch.tensor(np.stack(axes), dtype=f64),
        tip=torch.tensor(pending, dtype=f64),
        lower=torch.tensor(lo, dtype=torch.float32),
        upper=torch.tensor(hi, dtype=torch.float32),
        velocity=torch.tensor(vel, dtype=torch.float32),
        effort=torch.tensor(eff, dtype=torch.float32),
    )


def asset_path(*parts: str) -> Path:
    """Path of a file under the package's ``assets`` folder."""
    return Path(__file__).resolve().parent.parent.joinpath("assets", *parts)

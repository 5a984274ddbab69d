"""Torch forward kinematics against pybullet, the analytic Jacobian, and the URDF parser."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
import torch

from bcirl_cli.envs.fetch import ARM_JOINTS, EE_LINK, TORSO_HEIGHT, fetch_chain
from bcirl_cli.envs.fetch import URDF as FETCH_URDF
from bcirl_cli.envs.kinematics import parse_chain
from bcirl_cli.envs.trifinger import TIPS, finger_chains
from bcirl_cli.envs.trifinger import URDF as TRIFINGER_URDF
from bcirl_cli.errors import BcirlError


@pytest.fixture()
def client():
    c = pb.connect(pb.DIRECT)
    yield c
    pb.disconnect(physicsClientId=c)


def _pybullet_tips(client, urdf, joints, q, tip, locked=None):
    """Link-frame positions of ``tip`` from pybullet for each row of q."""
    rid = pb.loadURDF(str(urdf), useFixedBase=True, physicsClientId=client)
    count = pb.getNumJoints(rid, physicsClientId=client)
    info = [pb.getJointInfo(rid, i, physicsClientId=client) for i in range(count)]
    jid = {j[1].decode(): j[0] for j in info}
    lid = {j[12].decode(): j[0] for j in info}
    for name, value in (locked or {}).items():
        pb.resetJointState(rid, jid[name], value, physicsClientId=client)
    out = []
    for row in q:
        for name, value in zip(joints, row):
            pb.resetJointState(rid, jid[name], float(value), physicsClientId=client)
        state = pb.getLinkState(rid, lid[tip], computeForwardKinematics=True, physicsClientId=client)
        out.append(state[4])  # the URDF link frame (index 0 is the centre of mass)
    return np.array(out)


def _random_q(chain, n, seed):
    g = torch.Generator().manual_seed(seed)
    lo = chain.lower.double().clamp(min=-np.pi)
    hi = chain.upper.double().clamp(max=np.pi)
    return lo + (hi - lo) * torch.rand(n, chain.dof, generator=g, dtype=torch.float64)


def test_fetch_fk_matches_pybullet(client):
    chain = fetch_chain()
    assert tuple(chain.joint_names) == ARM_JOINTS
    q = _random_q(chain, 200, seed=0)
    ref = _pybullet_tips(client, FETCH_URDF, ARM_JOINTS, q.numpy(), EE_LINK, {"torso_lift_joint": TORSO_HEIGHT})
    assert np.abs(chain.forward(q).numpy() - ref).max() < 1e-5
    assert np.abs(chain.forward(q.float()).double().numpy() - ref).max() < 1e-5  # float32 too
    assert np.ptp(ref, axis=0).min() > 0.5  # the configurations really spread the arm around


def test_trifinger_fk_matches_pybullet(client):
    for chain, tip in zip(finger_chains(), TIPS):
        q = _random_q(chain, 100, seed=1)
        ref = _pybullet_tips(client, TRIFINGER_URDF, chain.joint_names, q.numpy(), tip)
        assert np.abs(chain.forward(q).numpy() - ref).max() < 1e-5
        assert np.abs(chain.forward(q.float()).double().numpy() - ref).max() < 1e-5


@pytest.mark.parametrize("which", ["fetch", "finger"])
def test_jacobian_matches_finite_differences(which):
    chain = fetch_chain() if which == "fetch" else finger_chains()[1]
    q = _random_q(chain, 16, seed=2)
    tip, jac = chain.jacobian(q)
    assert torch.allclose(tip, chain.forward(q))
    eps = 1e-6
    eye = torch.eye(chain.dof, dtype=torch.float64)
    num = torch.stack([(chain.forward(q + eps * e) - chain.forward(q - eps * e)) / (2 * eps) for e in eye], dim=-1)
    assert torch.allclose(jac, num, atol=1e-7)


def test_parse_chain_locks_and_errors():
    # locking the torso moves the end effector up by exactly the locked height
    low = parse_chain(FETCH_URDF, "base_link", EE_LINK, locked={"torso_lift_joint": 0.0})
    high = parse_chain(FETCH_URDF, "base_link", EE_LINK, locked={"torso_lift_joint": 0.3})
    q = torch.zeros(1, 7)
    assert torch.allclose(high.forward(q) - low.forward(q), torch.tensor([[0.0, 0.0, 0.3]]), atol=1e-6)
    # a tip offset is applied in the tip frame: at q = 0 the gripper points along +x
    off = parse_chain(FETCH_URDF, "base_link", EE_LINK, locked={"torso_lift_joint": 0.0}, tip_offset=(0.1, 0, 0))
    assert torch.allclose(off.forward(q) - low.forward(q), torch.tensor([[0.1, 0.0, 0.0]]), atol=1e-6)
    # limits come from the URDF; continuous joints are unbounded in the raw chain
    assert low.lower[1].item() == pytest.approx(-1.221) and low.upper[1].item() == pytest.approx(1.518)
    assert torch.isinf(low.lower[2]) and torch.isinf(low.upper[2])
    with pytest.raises(BcirlError, match="prismatic"):
        parse_chain(FETCH_URDF, "base_link", EE_LINK)  # the torso lift must be locked
    with pytest.raises(BcirlError, match="no joint chain"):
        parse_chain(FETCH_URDF, "base_link", "no_such_link")
    with pytest.raises(BcirlError, match="not on the chain"):
        parse_chain(FETCH_URDF, "base_link", EE_LINK, locked={"torso_lift_joint": 0.1, "head_pan_joint": 0.0})


def test_forward_is_batched():
    """A batch gives each configuration's own pose: rows never mix (speed is a benchmark's business)."""
    chain = fetch_chain()
    q = _random_q(chain, 4096, seed=3).float()
    one_by_one = torch.cat([chain.forward(q[i : i + 1]) for i in range(8)])
    assert torch.allclose(chain.forward(q)[:8], one_by_one, atol=1e-6)
    assert torch.allclose(chain.forward(q.flip(0))[-8:].flip(0), one_by_one, atol=1e-6)

"""Length scaling (Eq. 5) against the static solver: where ``F ~ lam, T ~ lam^2`` holds and where
it breaks (docs/length_scaling.md, "Checked in simulation"; figures from
benchmarks/bench_length_scaling.py)."""

from dataclasses import replace

import numpy as np
import pytest

from cablefx.config import CableSpec
from cablefx.representation.length_scaling import wrench_from_reference
from cablefx.sim import static_wrench

DOWN, UP = (0, 0, -1), (0, 0, 1)
L0 = 1.1
LAMS = (0.8 / L0, 1.4 / L0)


def _poses(pose):
    return {
        "hanging U": (pose([0, 0, 1.0], DOWN), pose([0.5, 0, 1.0], DOWN)),
        "skew": (pose([0, 0, 0.8], (1, 0, -1)), pose([0.6, -0.2, 0.5], (0, -1, 0))),
    }


def _scaled_wrench(spec, grip, fix, lam):
    """Gripper wrench of ``spec`` with the gripper pose scaled by lam about the fixture."""
    g = grip.copy()
    g[:3, 3] = fix[:3, 3] + lam * (grip[:3, 3] - fix[:3, 3])
    sol = static_wrench(spec, fix, g)
    assert sol.converged
    return sol.gripper_wrench


def _errors(w1, w0, lam):
    pred = wrench_from_reference(w0, lam)
    ef = np.linalg.norm(w1[:3] - pred[:3]) / np.linalg.norm(pred[:3])
    et = np.linalg.norm(w1[3:] - pred[3:]) / np.linalg.norm(pred[3:])
    return ef, et


def _soft(factor):
    base = CableSpec()
    return replace(
        base,
        bend_stiffness=base.bend_stiffness * factor,
        twist_stiffness=base.twist_stiffness * factor,
    )


@pytest.mark.parametrize("pose_name", ["hanging U", "skew"])
def test_rule_holds_when_stiffness_scales_with_lam_cubed(pose, pose_name):
    # EI, GJ ~ lam^3 is the similarity family: with the same segment count the discrete model is
    # exactly similar too, so only the solver tolerance is left (measured <= 0.2 %).
    grip, fix = _poses(pose)[pose_name]
    ref = CableSpec()
    w0 = _scaled_wrench(ref, grip, fix, 1.0)
    for lam in LAMS:
        spec = replace(
            ref.scaled(lam),
            bend_stiffness=ref.bend_stiffness * lam**3,
            twist_stiffness=ref.twist_stiffness * lam**3,
        )
        ef, et = _errors(_scaled_wrench(spec, grip, fix, lam), w0, lam)
        assert ef < 0.05 and et < 0.05, (lam, ef, et)
        assert ef < 0.01 and et < 0.01, (lam, ef, et)


def test_default_cable_breaks_the_rule_and_shorter_is_worse(pose):
    # Same EI for every length: elastic forces do not scale like weight. In the symmetric U the
    # weight share is exact (each clamp carries half), but the bending push-out of the clamps is
    # relatively larger on the short cable (measured eF: 72 % at 0.8 m, 23 % at 1.4 m).
    grip, fix = _poses(pose)["hanging U"]
    ref = CableSpec()
    w0 = _scaled_wrench(ref, grip, fix, 1.0)
    (lo, hi) = LAMS
    w_lo = _scaled_wrench(ref.scaled(lo), grip, fix, lo)
    w_hi = _scaled_wrench(ref.scaled(hi), grip, fix, hi)
    assert w_lo[2] == pytest.approx(lo * w0[2], rel=0.01)
    assert w_hi[2] == pytest.approx(hi * w0[2], rel=0.01)
    # Fx < 0: the cable pushes the gripper away from the fixture (+x); more so when shorter
    assert w_lo[0] / lo < w0[0] < w_hi[0] / hi < 0
    ef_lo, _ = _errors(w_lo, w0, lo)
    ef_hi, _ = _errors(w_hi, w0, hi)
    assert 0.05 < ef_hi < ef_lo < 1.0, (ef_lo, ef_hi)
    assert 0.5 < ef_lo < 1.0 and 0.15 < ef_hi < 0.35, (ef_lo, ef_hi)


def test_soft_cable_keeps_forces_but_not_clamp_torques(pose):
    # EI a hundredth of the default (B = 1.7e-4): gravity dominates and forces follow the rule
    # (measured eF 0.8 % and 0.3 %). The clamp torque is the elastic moment at the clamp,
    # EI * curvature there, so it does not grow as lam^2 (measured |T| 0.023, 0.026, 0.026 N·m at
    # 0.8, 1.1, 1.4 m): it is larger than the rule says for the short cable, smaller for the long.
    grip, fix = _poses(pose)["hanging U"]
    soft = _soft(0.01)
    w0 = _scaled_wrench(soft, grip, fix, 1.0)
    ratios = []
    for lam in LAMS:
        w1 = _scaled_wrench(soft.scaled(lam), grip, fix, lam)
        ef, _ = _errors(w1, w0, lam)
        assert ef < 0.02, (lam, ef)
        ratios.append(np.linalg.norm(w1[3:]) / (lam**2 * np.linalg.norm(w0[3:])))
    assert ratios[0] > 1.3 and ratios[1] < 0.8, ratios

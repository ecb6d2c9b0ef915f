"""Length scaling (Eq. 5) checked with the static solver.

For several clamp-pose pairs the 1.1 m reference cable is settled, then 0.8 m and 1.4 m cables in
the same poses scaled by lam = L1 / 1.1 about the fixture clamp (same orientations). The rule
``F1 = lam F0, T1 = lam**2 T0`` (gripper wrench, torque about the gripper clamp origin, which
moves with the pose) is compared with what the solver gives, for four cable families:

* ``default``: the default bundle, same cross-section and material for every length
  (``CableSpec.scaled``: mass ~ lam, same EI and GJ) -- the rule as the paper uses it;
* ``EI,GJ~lam^3``: the same, but EI and GJ scaled by lam**3, the one family for which the
  derivation in docs/length_scaling.md makes the rule exact;
* ``soft x0.1``, ``soft x0.01``: EI and GJ a tenth, a hundredth of the default (towards gravity
  domination);
* ``stiff x10``: EI and GJ ten times the default (stiffness-dominated).

eF = |F1 - lam F0| / |lam F0|, eT = |T1 - lam^2 T0| / |lam^2 T0|. ``n.c.``: the static solve did
not converge within the step budget (a stiff cable pushed together buckles and creeps).

``python benchmarks/bench_length_scaling.py`` (about a minute on one core).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, replace

import numpy as np

from cablefx.config import CableSpec
from cablefx.representation.length_scaling import bending_number, wrench_from_reference
from cablefx.sim import static_wrench

L0 = 1.1  # m, the reference cable
LENGTHS = (0.8, 1.4)  # m
DOWN, UP = (0.0, 0.0, -1.0), (0.0, 0.0, 1.0)


def clamp_pose(
    position: tuple[float, float, float],
    x_axis: tuple[float, float, float],
    y_hint: tuple[float, float, float] = (0.0, 1.0, 0.0),
) -> np.ndarray:
    """A 4x4 clamp pose at ``position`` whose +x axis (the cable's way out) is ``x_axis``.

    Parameters
    ----------
    position : tuple of float
        Clamp origin, m.
    x_axis : tuple of float
        Direction in which the cable leaves the clamp (normalised here).
    y_hint : tuple of float
        Roughly the clamp's y axis; replaced by world x when nearly parallel to ``x_axis``.

    Returns
    -------
    ndarray, shape (4, 4)
    """
    x = np.asarray(x_axis, float) / np.linalg.norm(x_axis)
    h = np.asarray(y_hint, float)
    if abs(h @ x) > 0.9:
        h = np.array([1.0, 0.0, 0.0])
    z = np.cross(x, h)
    z /= np.linalg.norm(z)
    t = np.eye(4)
    t[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    t[:3, 3] = position
    return t


#: name -> (gripper pose, fixture pose) for the 1.1 m cable; the same pairs as tests/sim.
POSES: dict[str, tuple[np.ndarray, np.ndarray]] = {
    "hanging U": (clamp_pose((0, 0, 1.0), DOWN), clamp_pose((0.5, 0, 1.0), DOWN)),
    "above floor": (clamp_pose((0, 0, 1.0), DOWN), clamp_pose((0.3, 0.1, 0.3), UP)),
    "skew": (clamp_pose((0, 0, 0.8), (1, 0, -1)), clamp_pose((0.6, -0.2, 0.5), (0, -1, 0))),
}


def scale_pose(pose: np.ndarray, centre: np.ndarray, lam: float) -> np.ndarray:
    """``pose`` with its position scaled by ``lam`` about ``centre``, orientation unchanged."""
    out = pose.copy()
    out[:3, 3] = centre + lam * (pose[:3, 3] - centre)
    return out


def family(stiffness_factor: float = 1.0, cube: bool = False):
    """Cable of length ``L0 * lam`` of one family, as a function of lam.

    Parameters
    ----------
    stiffness_factor : float
        EI and GJ relative to the default cable, at the reference length.
    cube : bool
        Scale EI and GJ by ``lam**3`` (the similarity family) instead of keeping them.

    Returns
    -------
    callable
        ``lam -> CableSpec``.
    """
    base = CableSpec()
    ref = replace(
        base,
        bend_stiffness=base.bend_stiffness * stiffness_factor,
        twist_stiffness=base.twist_stiffness * stiffness_factor,
    )

    def make(lam: float) -> CableSpec:
        spec = ref.scaled(lam)
        if cube:
            spec = replace(
                spec,
                bend_stiffness=ref.bend_stiffness * lam**3,
                twist_stiffness=ref.twist_stiffness * lam**3,
            )
        return spec

    return make


FAMILIES = {
    "default": family(),
    "EI,GJ~lam^3": family(cube=True),
    "soft x0.1": family(0.1),
    "soft x0.01": family(0.01),
    "stiff x10": family(10.0),
}


@dataclass(frozen=True)
class Row:
    """One comparison of a scaled cable with the rule."""

    family: str
    pose: str
    length: float
    bending: float  # B = EI / (M g L^2) of this cable
    force: float  # |F1|, N
    torque: float  # |T1|, N·m
    e_force: float  # |F1 - lam F0| / |lam F0|
    e_torque: float  # |T1 - lam^2 T0| / |lam^2 T0|
    converged: bool
    seconds: float


def compare(name: str, make, pose_name: str, max_steps: int) -> list[Row]:
    """Settle the reference and the two scaled cables of one family in one pose pair.

    Parameters
    ----------
    name : str
        Family name, for the table.
    make : callable
        ``lam -> CableSpec``.
    pose_name : str
        Key of :data:`POSES`.
    max_steps : int
        Relaxation step budget per solve.

    Returns
    -------
    list of Row
        The reference (eF = eT = 0) and one row per scaled length.
    """
    grip, fix = POSES[pose_name]
    centre = fix[:3, 3]
    rows = []
    ref = None
    for length in (L0, *LENGTHS):
        lam = length / L0
        spec = make(lam)
        t0 = time.perf_counter()
        sol = static_wrench(
            spec, fix, scale_pose(grip, centre, lam), max_steps=max_steps, strict=False
        )
        seconds = time.perf_counter() - t0
        w = sol.gripper_wrench
        if ref is None:
            ref = w
        pred = wrench_from_reference(ref, lam)
        rows.append(
            Row(
                family=name,
                pose=pose_name,
                length=length,
                bending=bending_number(spec.bend_stiffness, spec.mass, spec.length),
                force=float(np.linalg.norm(w[:3])),
                torque=float(np.linalg.norm(w[3:])),
                e_force=float(np.linalg.norm(w[:3] - pred[:3]) / np.linalg.norm(pred[:3])),
                e_torque=float(np.linalg.norm(w[3:] - pred[3:]) / np.linalg.norm(pred[3:])),
                converged=sol.converged,
                seconds=seconds,
            )
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    """Print the length-scaling table (Markdown).

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="*", default=list(FAMILIES), choices=list(FAMILIES))
    parser.add_argument("--max-steps", type=int, default=8000, help="relaxation steps per solve")
    args = parser.parse_args(argv)

    print("| cable | pose | L (m) | B | abs F (N) | eF | abs T (N·m) | eT |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    total = 0.0
    for name in args.families:
        for pose_name in POSES:
            for r in compare(name, FAMILIES[name], pose_name, args.max_steps):
                total += r.seconds
                if r.length == L0:
                    ef = et = "ref"
                elif not r.converged:
                    ef = et = "n.c."
                else:
                    ef, et = f"{100 * r.e_force:.2f} %", f"{100 * r.e_torque:.2f} %"
                print(
                    f"| {r.family} | {r.pose} | {r.length:.1f} | {r.bending:.2g} | "
                    f"{r.force:.3f} | {ef} | {r.torque:.4f} | {et} |"
                )
    print(f"\nstatic solves: {total:.1f} s in all")


if __name__ == "__main__":
    main()

"""Eq. (4) reconstruction error against the number of consecutive missing points.

Smooth synthetic cables, 1.1 m and 51 nodes (22 mm apart); every possible position of the gap
is tried and the worst and mean point error reported, in mm. Run:
``python benchmarks/bench_missing_points.py``.
"""

from __future__ import annotations

import numpy as np

from cablefx.representation import interpolation_weights
from cablefx.representation.synthetic import bent_cable


def catenary(length: float = 1.1, n: int = 51, a: float = 0.4) -> np.ndarray:
    s = np.linspace(-0.3, length - 0.3, n)
    x, z = a * np.arcsinh(s / a), np.sqrt(a**2 + s**2) - a
    return np.stack([0.8 * x, 0.6 * x, z], axis=-1)


def gap_errors(cable: np.ndarray, k: int, where: str) -> np.ndarray:
    n = len(cable)
    starts = {"interior": range(1, n - k), "gripper end": [0], "clamp end": [n - k]}[where]
    errs = []
    for start in starts:
        mask = np.ones(n, bool)
        mask[start : start + k] = False
        filled = interpolation_weights(mask) @ np.where(mask[:, None], cable, 0.0)
        errs.append(np.linalg.norm(filled - cable, axis=1)[~mask].max())
    return np.array(errs) * 1e3


def main() -> None:
    cables = {
        "sine-bent": bent_cable(),
        "sine-bent, strong": bent_cable(bend=1.5, twist=0.6),
        "catenary": catenary(),
    }
    print("Eq. (4) error, mm (worst / mean over gap positions), 1.1 m cable, 51 nodes")
    print(f"{'cable':<20}{'gap':<14}" + "".join(f"{f'k={k}':>16}" for k in (1, 2, 3, 5)))
    for name, cable in cables.items():
        for where in ("interior", "gripper end", "clamp end"):
            cells = []
            for k in (1, 2, 3, 5):
                e = gap_errors(cable, k, where)
                cells.append(f"{e.max():7.3f} / {e.mean():6.3f}")
            print(f"{name:<20}{where:<14}" + "".join(f"{c:>16}" for c in cells))


if __name__ == "__main__":
    main()

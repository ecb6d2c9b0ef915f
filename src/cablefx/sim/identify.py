"""Cable identification: mass, EI and GJ (optionally the fixture's offset) from static poses.

``scipy.optimize.least_squares`` fits the static solver (:func:`cablefx.sim.static_wrench`)
to the measured cable wrenches, weighted by the stated noise σ, over the logarithms of the
cable parameters (they are positive and span decades; a relative step is the natural one).
Every static solve is warm-started from the settled state of the same pose at the nearest
earlier parameters, and the fit runs in two phases: a coarse relaxation tolerance while far
from the optimum, then the fine one. The uncertainty is ``s² (JᵀJ)⁻¹`` from a central-
difference Jacobian at the solution. Method and measured accuracy: docs/identification.md.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError, DataError, SimulationError
from cablefx.sim.identify_poses import StaticPoses, markers_at
from cablefx.sim.static import static_wrench

#: The fitted cable parameters, in this order (``CableSpec`` field names).
CABLE_PARAMS = ("mass", "bend_stiffness", "twist_stiffness")
OFFSET_PARAMS = ("fixture_dx", "fixture_dy", "fixture_dz")
#: Relaxation tolerance (N, N·m per 20 steps) of the coarse and the fine phase.
COARSE_TOL, FINE_TOL = 1e-4, 1e-6
#: Finite-difference steps: 1 % in log space, 2 mm for the offset.
LOG_STEP, OFFSET_STEP = 0.01, 0.002
#: A cold start at the solution that differs from the warm-started one by more than this many
#: σ in any component means the warm starts followed another equilibrium: fit again from the
#: cold states, at most this many times.
BRANCH_JUMP, MAX_BRANCH_RESTARTS = 0.5, 2
#: How far the fit may move: a factor of 10 either way from the initial guess, ±0.2 m offset.
LOG_BOUND, OFFSET_BOUND = np.log(10.0), 0.2


@dataclass
class IdentifyResult:
    """What :func:`identify` found.

    Attributes
    ----------
    spec : CableSpec
        The initial spec with the identified mass (kg), EI and GJ (N·m²).
    names : tuple of str
        Fitted parameters: those of :data:`CABLE_PARAMS` asked for (+ :data:`OFFSET_PARAMS`).
    values : ndarray (P,)
        Identified values (kg, N·m², N·m², m).
    std : ndarray (P,)
        One-σ uncertainties, same units (first order: value × σ of its logarithm).
    covariance : ndarray (P, P)
        ``s² (JᵀJ)⁻¹`` of the fitted variables (log values, m for the offset).
    noise_scale : float
        ``s``: RMS of the weighted residuals with the degrees of freedom removed; 1 when the
        stated noise σ is the true one.
    residuals : ndarray (N, 6)
        Measured minus fitted wrench at the solution, N / N·m.
    marker_residuals : ndarray (N, K, 3) or None
        Measured minus fitted marker positions, m (NaN where unseen).
    fixture_offset : ndarray (3,)
        Added to every fixture position, m (zero unless fitted).
    n_solves, relax_steps : int
        Static solves and relaxation steps taken in all.
    wall_s : float
        Wall time, s.
    status : dict
        ``least_squares`` outcome per phase (``nfev``, ``njev``, ``message``, ``cost``).
    """

    spec: CableSpec
    names: tuple[str, ...]
    values: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    noise_scale: float
    residuals: np.ndarray
    marker_residuals: np.ndarray | None
    fixture_offset: np.ndarray
    n_solves: int
    relax_steps: int
    wall_s: float
    status: dict[str, Any] = field(default_factory=dict)

    def report(self) -> dict[str, Any]:
        """JSON-ready summary: estimates, uncertainties, correlations, residuals, cost."""
        sd_log = np.sqrt(np.diag(self.covariance))
        corr = self.covariance / np.outer(sd_log, sd_log)
        out: dict[str, Any] = {
            "estimate": dict(zip(self.names, self.values.tolist(), strict=True)),
            "std": dict(zip(self.names, self.std.tolist(), strict=True)),
            "relative_std": {
                n: float(sd_log[i]) for i, n in enumerate(self.names) if n in CABLE_PARAMS
            },
            "correlation": corr.tolist(),
            "noise_scale_s": self.noise_scale,
            "residuals_wrench": self.residuals.tolist(),
            "rms_force_residual_N": float(np.sqrt(np.mean(self.residuals[:, :3] ** 2))),
            "rms_torque_residual_Nm": float(np.sqrt(np.mean(self.residuals[:, 3:] ** 2))),
            "fixture_offset_m": self.fixture_offset.tolist(),
            "n_static_solves": self.n_solves,
            "relaxation_steps": self.relax_steps,
            "wall_seconds": self.wall_s,
            "phases": self.status,
            "spec": self.spec.to_dict(),
        }
        if self.marker_residuals is not None:
            out["residuals_markers_m"] = self.marker_residuals.tolist()
        return out


class _Model:
    """Weighted residuals of the static solver over the poses, with warm starts.

    ``x`` holds the log cable parameters (and the fixture offset, m). The settled state of
    every pose is kept for each evaluated ``x``; a new solve starts from the state of the
    nearest one, so after the first cold evaluation each solve begins near its equilibrium.
    """

    def __init__(self, poses: StaticPoses, base: CableSpec, sigma: np.ndarray,
                 params: tuple[str, ...], fit_offset: bool, sigma_marker: float,
                 max_steps: int) -> None:  # fmt: skip
        self.poses, self.base, self.sigma, self.params = poses, base, sigma, params
        self.fit_offset, self.sigma_marker, self.max_steps = fit_offset, sigma_marker, max_steps
        self.tol = COARSE_TOL
        self.states: list[tuple[np.ndarray, list[np.ndarray]]] = []
        self.n_solves = self.relax_steps = 0
        self.seen = None if poses.markers is None else ~np.isnan(poses.markers[..., 0])
        self.last: tuple[np.ndarray, np.ndarray] | None = None

    def spec(self, x: np.ndarray) -> CableSpec:
        vals = np.exp(x[: len(self.params)])
        return replace(self.base, **{n: float(v) for n, v in zip(self.params, vals, strict=True)})

    def offset(self, x: np.ndarray) -> np.ndarray:
        nc = len(self.params)
        return np.asarray(x[nc : nc + 3], float) if self.fit_offset else np.zeros(3)

    def solve(self, x: np.ndarray, warm_from: list | None = None, cold: bool = False) -> list:
        """The static solution of every pose at ``x`` (``cold``: from the smooth initial shape)."""
        spec, off = self.spec(x), self.offset(x)
        near = None if cold else warm_from if warm_from is not None else self._nearest(x)
        sols, states = [], []
        for i in range(self.poses.n_poses):
            fix = self.poses.fixture_pose[i].copy()
            fix[:3, 3] += off
            qpos0 = None if near is None else near[i]
            try:
                sol = static_wrench(spec, fix, self.poses.gripper_pose[i], tol=self.tol,
                                    max_steps=self.max_steps, qpos0=qpos0)  # fmt: skip
            except SimulationError as exc:
                raise SimulationError(
                    f"pose {i}: the static solver could not settle the cable (mass "
                    f"{spec.mass:.4g} kg, EI {spec.bend_stiffness:.4g}, GJ "
                    f"{spec.twist_stiffness:.4g} N·m²): {exc}"
                ) from None
            self.n_solves += 1
            self.relax_steps += sol.steps
            sols.append(sol)
            states.append(sol.qpos)
        self.states.append((np.array(x, float), states))
        del self.states[:-8]  # the last few points are all a warm start ever needs
        return sols

    def _nearest(self, x: np.ndarray) -> list[np.ndarray] | None:
        if not self.states:
            return None
        # the latest of equally near points: after the branch check, the cold states at x
        return min(reversed(self.states), key=lambda st: np.max(np.abs(x - st[0])))[1]

    def residuals(self, x: np.ndarray, sols: list | None = None) -> np.ndarray:
        """Weighted (model − measured) residuals, (N·6 [+ seen markers·3],)."""
        if sols is None and self.last is not None and np.array_equal(self.last[0], x):
            return self.last[1]  # least_squares asks for the Jacobian where it just evaluated
        sols = self.solve(x) if sols is None else sols
        r = self._weighted(sols)
        self.last = (np.array(x, float), r)
        return r

    def _weighted(self, sols: list) -> np.ndarray:
        w = np.array([s.gripper_wrench for s in sols])
        r = ((w - self.poses.wrench) / self.sigma).ravel()
        if self.seen is None:
            return r
        model = np.array([markers_at(s.nodes, self.base, self.poses.marker_arc_length)
                          for s in sols])  # fmt: skip
        dm = (model - self.poses.markers)[self.seen] / self.sigma_marker
        return np.concatenate([r, dm.ravel()])

    def steps(self) -> np.ndarray:
        n = len(self.params)
        return np.r_[[LOG_STEP] * n, [OFFSET_STEP] * (3 if self.fit_offset else 0)]

    def jacobian(self, x: np.ndarray, central: bool = False) -> np.ndarray:
        """Finite-difference Jacobian, each column warm-started from the solution at ``x``."""
        base_states = self._nearest(x)
        r0 = None if central else self.residuals(x)
        cols = []
        for j, h in enumerate(self.steps()):
            e = np.zeros_like(x)
            e[j] = h
            rp = self.residuals(x + e, self.solve(x + e, base_states))
            if central:
                rm = self.residuals(x - e, self.solve(x - e, base_states))
                cols.append((rp - rm) / (2 * h))
            else:
                cols.append((rp - r0) / h)
        return np.stack(cols, axis=1)


def identify(
    poses: StaticPoses,
    initial: CableSpec | None = None,
    fit_fixture_offset: bool = False,
    sigma_force: float = 0.3,
    sigma_torque: float = 0.03,
    sigma_marker: float = 0.002,
    params: tuple[str, ...] = CABLE_PARAMS,
    max_nfev: int = 40,
    max_steps: int = 20000,
) -> IdentifyResult:
    """Fit the cable's mass, EI and GJ (and optionally the fixture offset) to static poses.

    Parameters
    ----------
    poses : StaticPoses
        N poses; N must be at least the number of fitted parameters (3, or 6 with the offset).
    initial : CableSpec, optional
        Initial guess, and the properties that are not fitted (length, radius, segments,
        damping); default ``CableSpec()``.
    fit_fixture_offset : bool
        Also fit one translation (m) added to every fixture position.
    sigma_force, sigma_torque, sigma_marker : float
        Stated noise σ per force component (N), torque component (N·m) and marker
        coordinate (m): the residual weights.
    params : tuple of str
        The cable parameters to fit, a non-empty subset of :data:`CABLE_PARAMS`; the others
        keep their ``initial`` values (e.g. a mass known from weighing).
    max_nfev : int
        Residual evaluations allowed per phase.
    max_steps : int
        Relaxation steps allowed per static solve (:func:`~cablefx.sim.static_wrench`).

    Returns
    -------
    IdentifyResult

    Raises
    ------
    DataError
        Fewer poses than parameters, markers beyond the cable, clamps too far apart.
    ConfigError
        A non-positive or non-finite σ.
    SimulationError
        A pose the static solver cannot settle (named with the parameters tried).
    """
    t0 = time.perf_counter()
    base = initial or CableSpec()
    params = _check_options(params, sigma_force, sigma_torque, sigma_marker)
    n_par = len(params) + (3 if fit_fixture_offset else 0)
    if poses.n_poses < n_par:
        raise DataError(
            f"{poses.n_poses} poses cannot determine {n_par} parameters; give at least {n_par}"
        )
    poses.check_cable(base)
    sigma = np.r_[[sigma_force] * 3, [sigma_torque] * 3]
    model = _Model(poses, base, sigma, params, fit_fixture_offset, sigma_marker, max_steps)
    x0 = np.log([getattr(base, n) for n in params])
    lo, hi = x0 - LOG_BOUND, x0 + LOG_BOUND
    if fit_fixture_offset:
        x0 = np.r_[x0, np.zeros(3)]
        lo, hi = np.r_[lo, [-OFFSET_BOUND] * 3], np.r_[hi, [OFFSET_BOUND] * 3]
    status: dict[str, Any] = {}
    x = _fit(model, x0, (lo, hi), "coarse", COARSE_TOL, 1e-3, max_nfev, status)
    x = _fit(model, x, (lo, hi), "fine", FINE_TOL, 1e-6, max_nfev, status)
    for restart in range(1, MAX_BRANCH_RESTARTS + 1):
        if _branch_jump(model, x, status) < BRANCH_JUMP:
            break
        x = _fit(model, x, (lo, hi), f"restart {restart}", FINE_TOL, 1e-6, max_nfev, status)
    return _result(model, x, n_par, status, t0)


def _check_options(params, sigma_force, sigma_torque, sigma_marker) -> tuple[str, ...]:
    """The fitted names in :data:`CABLE_PARAMS` order; ConfigError for bad names or σ."""
    for name, s in (("sigma_force", sigma_force), ("sigma_torque", sigma_torque),
                    ("sigma_marker", sigma_marker)):  # fmt: skip
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not np.isfinite(s) or s <= 0:
            raise ConfigError(f"{name} must be a finite number > 0, got {s!r}")
    params = tuple(params)
    if not params or len(set(params)) != len(params) or set(params) - set(CABLE_PARAMS):
        raise ConfigError(
            f"params must be distinct names out of {list(CABLE_PARAMS)}, got {list(params)}"
        )
    return tuple(n for n in CABLE_PARAMS if n in params)


def _branch_jump(model: _Model, x: np.ndarray, status: dict[str, Any]) -> float:
    """Largest |warm − cold| wrench difference at ``x`` over the poses, in σ.

    Warm starts follow the equilibrium that the initial guess's shapes lead to; a cold start
    (the smooth initial shape) is the reproducible reference, the same for any initial guess
    and the one ``simulate_poses`` measures. The cold states become the nearest ones, so a
    refit starts from them.
    """
    warm = [s.gripper_wrench for s in model.solve(x)]
    cold = [s.gripper_wrench for s in model.solve(x, cold=True)]
    jump = max(float(np.max(np.abs(w - c) / model.sigma)) for w, c in zip(warm, cold, strict=True))
    status.setdefault("branch_jump_sigma", []).append(jump)
    return jump


def _fit(model: _Model, x: np.ndarray, bounds: tuple, phase: str, tol: float, ftol: float,
         max_nfev: int, status: dict[str, Any]) -> np.ndarray:  # fmt: skip
    """One ``least_squares`` phase at relaxation tolerance ``tol``; records it in ``status``."""
    model.tol, model.last = tol, None
    fit = least_squares(model.residuals, x, jac=lambda v: model.jacobian(v), bounds=bounds,
                        x_scale=model.steps() / LOG_STEP, ftol=ftol, xtol=1e-5, gtol=1e-8,
                        max_nfev=max_nfev, method="trf")  # fmt: skip
    status[phase] = {"nfev": int(fit.nfev), "njev": int(fit.njev or 0),
                     "cost": float(fit.cost), "message": fit.message}  # fmt: skip
    return fit.x


def _result(model: _Model, x: np.ndarray, n_par: int, status: dict, t0: float) -> IdentifyResult:
    """Covariance from a central-difference Jacobian at ``x`` and the residuals there."""
    sols = model.solve(x)
    r = model.residuals(x, sols)
    jac = model.jacobian(x, central=True)
    dof = max(r.size - n_par, 1)
    s = float(np.sqrt(np.sum(r**2) / dof))
    jtj = jac.T @ jac
    if np.linalg.cond(jtj) > 1e12:
        raise DataError(
            "the poses do not determine the parameters (JᵀJ is singular): roll the gripper "
            "about the cable's exit axis and vary height and tilt (docs/identification.md)"
        )
    cov = s**2 * np.linalg.inv(jtj)
    sd = np.sqrt(np.diag(cov))
    values = x.copy()
    nc = len(model.params)
    values[:nc] = np.exp(x[:nc])
    std = sd.copy()
    std[:nc] = values[:nc] * sd[:nc]
    w = np.array([sol.gripper_wrench for sol in sols])
    marker_res = None
    if model.poses.markers is not None:
        fitted = np.array([markers_at(sol.nodes, model.base, model.poses.marker_arc_length)
                           for sol in sols])  # fmt: skip
        marker_res = model.poses.markers - fitted
    names = model.params + (OFFSET_PARAMS if model.fit_offset else ())
    return IdentifyResult(
        spec=model.spec(x), names=names, values=values, std=std, covariance=cov,
        noise_scale=s, residuals=model.poses.wrench - w, marker_residuals=marker_res,
        fixture_offset=model.offset(x), n_solves=model.n_solves,
        relax_steps=model.relax_steps, wall_s=time.perf_counter() - t0, status=status,
    )  # fmt: skip

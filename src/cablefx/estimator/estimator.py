"""The real-time cable effect estimator: feature points in, cable wrench on the gripper out.

See docs/estimator.md for the API, the streaming semantics and the failure modes.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any, Literal

import numpy as np

from cablefx.config.errors import ConfigError, DataError
from cablefx.estimator.feature_path import (
    DEFAULT_MIN_POINTS,
    DEFAULT_POINT_FILTER,
    FILL_TAU,
    LEGACY_GRIPPER_VELOCITY,
    SPEED_LIMIT,
    FeaturePath,
)
from cablefx.estimator.features import RIGID
from cablefx.estimator.history import lag_error, lag_indices
from cablefx.estimator.inference import ModelRunner
from cablefx.estimator.run_config import read_run, read_run_config
from cablefx.estimator.streaming import _Streaming
from cablefx.estimator.tool_axis import (
    ORIENTATION_HOWTO,
    axis_point,
    axis_velocity,
    check_orientation,
    fast_axis,
    insert,
)
from cablefx.estimator.validation import (
    TOO_FAST,
    EstimatorInputError,
    check_twist,
    fill_frames,
    missing_twist,
    points_array,
    real_array,
    scatter_checked,
    screen,
    warn_unmatched_history,
)
from cablefx.representation import features_to_reference, get, wrench_from_reference

OnInsufficient = Literal["raise", "nan"]
# read_run_config: re-exported, callers import it from here.
__all__ = ["CableEffectEstimator", "EstimatorInputError", "read_run_config"]


class CableEffectEstimator(_Streaming):
    """Estimate the wrench a cable exerts on the gripper clamp from its feature points.

    Build it with :meth:`load`. Positions are the configured feature points, world frame, m,
    point 0 at the gripper and point m−1 at the fixed clamp; NaN (any coordinate) marks a
    missing point. Outputs are ``[Fx, Fy, Fz, Tx, Ty, Tz]`` in N and N·m, world frame, torque
    about the gripper clamp origin.

    Attributes
    ----------
    node_indices : tuple of int
        Cable nodes used as feature points (of the training cable's ``n_nodes``).
    n_points : int
        m, the number of feature points ``predict`` and ``step`` expect.
    representation : str
    history : int
        Frames per sample (> 1 only for ``efm_seq`` and ``efm_stack``).
    dt : float
        Frame period the model was trained at, s.
    cable_length : float
        Length of the trained cable L0, m.
    length : float
        Length of the cable being estimated L1, m (``cable_length`` unless rescaled).
    gripper_velocity : {"difference", "twist", "legacy"}
        How the run obtains node 0's velocity (config.json; "legacy" for runs saved before it
        was recorded): see ``twist=`` of :meth:`predict` and :meth:`step`.
    tool_axis : bool
        Whether the run has the tool-axis point (config.json; False for runs saved before it
        was recorded): then ``orientation=`` is required (:meth:`predict`, :meth:`step`).
    last_valid : bool
        Whether the last ``predict`` / ``step`` that returned gave a finite wrench for every
        frame (a call that raised leaves it unchanged).
    """

    def __init__(
        self,
        model: Any,
        config: dict[str, Any],
        *,
        run_dir: Path | None = None,
        length: float | None = None,
        onnx_session: Any = None,
        on_insufficient: OnInsufficient = "raise",
        min_points: int = DEFAULT_MIN_POINTS,
        tau: float = FILL_TAU,
        velocity_exponent: float = 0.5,
    ) -> None:
        if on_insufficient not in ("raise", "nan"):
            raise ConfigError(f"on_insufficient must be 'raise' or 'nan', got {on_insufficient!r}")
        if config["representation"] == RIGID:
            raise ConfigError(
                "this run is the rigid-payload baseline: its input is the clamp orientation, not "
                "feature points; use cablefx.models.load(RUN / 'model') directly"
            )
        self._rep = get(config["representation"])
        self.model = model
        self.config = config
        self.run_dir = run_dir
        self.node_indices = tuple(config["node_indices"])
        self.n_points = len(self.node_indices)
        self.representation = self._rep.name
        self.history = int(config["history"]) if self._rep.needs_history else 1
        self.dt = float(config["dt"])
        self.cable_length = float(config["cable_length"])
        self.on_insufficient = on_insufficient
        if isinstance(min_points, bool) or not 2 <= int(min_points) <= self.n_points:
            raise ConfigError(f"min_points must lie in [2, {self.n_points}], got {min_points!r}")
        self.min_points = int(min_points)
        self.tau = float(tau)
        self.velocity_exponent = float(velocity_exponent)
        #: The one feature path (docs/estimator.md): the same object training used.
        self.path = FeaturePath(
            self.representation,
            self.node_indices,
            self.dt,
            history=self.history,
            cable_length=self.cable_length,
            gripper_velocity=config.get("gripper_velocity", LEGACY_GRIPPER_VELOCITY),
            tau=self.tau,
            min_points=self.min_points,
            point_filter=config.get("point_filter", DEFAULT_POINT_FILTER),
            n_nodes=config.get("n_nodes"),
            tracker=config.get("tracker"),
            arc=config.get("arc_lengths"),
            tool_axis=bool(config.get("tool_axis", False)),
            tool_length=config.get("tool_axis_length_m"),
        )
        # Eq. 4 of predict's given velocities fills on the same arc as the path.
        self._arc = self.path.arc
        self.gripper_velocity = self.path.gripper_velocity
        self.tool_axis = self.path.tool_axis
        self._warned = False
        k = self.path.n_inputs  # the model's points: m, plus the tool-axis point
        state = (self.history, k, 3) if self._rep.needs_history else (k, 3)
        #: The model behind one call (estimator/inference.py), with the batch-1 buffers.
        self.runner = ModelRunner(model, self._rep, state, onnx_session)
        self._frame_shape = (self.n_points, 3)
        self.length = self.cable_length
        self._lam = 1.0
        if length is not None:
            self._set_length(length)
        self.last_valid = True
        self.last_valid_mask = np.ones(0, dtype=bool)
        self.reset()

    # Construction ----------------------------------------------------------------------------
    @classmethod
    def load(
        cls,
        run_dir: str | Path,
        length: float | None = None,
        *,
        onnx: bool = False,
        on_insufficient: OnInsufficient = "raise",
        min_points: int = DEFAULT_MIN_POINTS,
        tau: float = FILL_TAU,
        threads: int | None = 1,
    ) -> CableEffectEstimator:
        """Load a run directory written by ``cablefx train``.

        Read by ``run_config.read_run`` (JSON, safetensors, ONNX; nothing is executed).

        Parameters
        ----------
        run_dir : path
        length : float, optional
            Length L1 of the cable to estimate, m; default the trained length (no scaling).
        onnx : bool
            Run the exported ``model.onnx`` with ONNX Runtime (one thread); ``cablefx export
            --run RUN --onnx`` writes it. Default: the torch module, eval mode, no grad.
        on_insufficient : {"raise", "nan"}
            What a frame with too few points gives: ``EstimatorInputError`` or a NaN wrench
            with ``last_valid = False``.
        min_points : int
            Fewest measured points of a usable frame (default 3); a frame whose first and last
            points are both missing is never usable.
        tau : float
            Eq. 4 decay time of ``step``'s hold of a lost point, s.
        threads : int or None
            Sets torch's intra-op threads for the process (default 1, the real-time setting;
            None leaves it alone).
        """
        run = Path(run_dir)
        cfg, model, session = read_run(run, onnx=onnx)
        if threads is not None and hasattr(model, "export_module"):
            import torch

            torch.set_num_threads(int(threads))
        return cls(
            model,
            cfg,
            run_dir=run,
            length=length,
            onnx_session=session,
            on_insufficient=on_insufficient,
            min_points=min_points,
            tau=tau,
        )

    def _set_length(self, length: float) -> None:
        if isinstance(length, bool) or not isinstance(length, (int, float)) or not length > 0:
            raise ConfigError(f"length must be a positive number of metres, got {length!r}")
        if not math.isfinite(length):
            raise ConfigError(f"length must be finite, got {length!r}")
        self.length = float(length)
        self._lam = self.length / self.cable_length
        # A private copy: with_length's shallow copy must not move the original's bounds.
        self.path = copy.copy(self.path)
        self.path.set_length(self.length)

    def with_length(self, length: float) -> CableEffectEstimator:
        """A copy for a cable of length ``length`` (m), by the length scaling of Eq. 5."""
        other = copy.copy(self)
        other._set_length(length)
        other.reset()
        return other

    # Input checks (estimator/validation.py) ------------------------------------------------
    def _points(self, name: str, a: Any, ndims: tuple[int, ...]) -> np.ndarray:
        return points_array(name, a, self.n_points, ndims)

    def _screen(self, p: np.ndarray, pm: np.ndarray, what: str) -> np.ndarray:
        """(B,) usable frames; raises in the default mode (then nothing is recorded)."""
        return screen(self.path, p, pm, what, self.on_insufficient == "raise")

    def _record(self, usable: np.ndarray) -> None:
        self.last_valid = bool(usable.all())
        self.last_valid_mask = usable.copy()

    def _checked(self, w: np.ndarray, usable: np.ndarray, what: str) -> np.ndarray:
        """(B, 6) wrenches, non-finite ones refused; records ``last_valid`` when it returns."""
        out, usable = scatter_checked(w, usable, what, self.on_insufficient == "raise")
        self._record(usable)
        return out

    def _twist_for(self, twist: Any, n: int | None, derive: bool = True) -> np.ndarray | None:
        """The validated twist, or None; a twist run without one raises when node 0's velocity
        must be derived (``derive``; not when the caller gave velocities)."""
        if twist is not None:
            return check_twist(twist, n)
        if derive:
            self._warned = missing_twist(self.path, self._warned)
        return None

    def _axis_for(self, orientation: Any, n: int | None) -> np.ndarray | None:
        """The validated clamp axis (3,) or (n, 3); None for a run without the tool axis
        (validated and ignored); a tool-axis run without one raises, naming the argument."""
        if orientation is None:
            if self.tool_axis:
                raise DataError(f"this run was trained with the tool axis: {ORIENTATION_HOWTO}")
            return None
        axis = fast_axis(orientation) if n is None else check_orientation(orientation, n)
        return axis if self.tool_axis else None

    # Core ------------------------------------------------------------------------------------
    def _wrench(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Filled states (B, m, 3) or (B, T, m, 3) → wrench (B, 6), length scaling included."""
        if self._lam != 1.0:
            # About the fixed clamp (the last point), which the similarity leaves in place.
            c = p[..., -1:, :]
            p0, v = features_to_reference(p - c, v, self._lam, None, self.velocity_exponent)
            p = p0 + c
        w = self.runner(p, v)
        return w if self._lam == 1.0 else wrench_from_reference(w, self._lam)

    def predict(
        self,
        positions: Any,
        velocities: Any = None,
        *,
        times: Any = None,
        twist: Any = None,
        orientation: Any = None,
    ) -> np.ndarray:
        """Cable wrench for feature-point measurements.

        Parameters
        ----------
        positions : array_like, shape (B, m, 3) or (m, 3)
            Feature points, world frame, m; NaN marks a missing point. Real floating or integer
            dtype only.
        velocities : array_like, same shape, optional
            m/s. Given: every frame is independent, missing points (of positions or velocities)
            are filled by the Bézier of Eq. 4 with μ = 0. None: a single frame gets zero
            velocity (right at rest, wrong in motion); a batch is a sequence of frames taken at
            ``times``, exactly as :meth:`step` would see them from a fresh start (the feature
            path's streaming mode: backward differences, first frame's velocity 0, Eq. 4 hold).
            With ``history > 1`` a batch is always a time sequence, padded with its first frame.
        times : array_like, shape (B,), optional
            Frame times of a sequence, s, strictly increasing; default ``arange(B) * dt``.
        twist : array_like, shape (B, 6) or (6,), optional
            Gripper twist ``[v; ω]`` per frame, m/s and rad/s, world frame. Required by runs
            trained with ``gripper_velocity="twist"``; validated and ignored by "difference" runs.
        orientation : array_like, shape (B, 4) / (B, 3, 3), or (4,) / (3, 3), optional
            Gripper clamp (TCP) orientation per frame, world frame: a unit quaternion w x y z or
            a rotation matrix. Required by runs with the tool axis (``tool_axis``); validated
            and ignored by the others. With ``velocities`` given, a tool-axis run also needs
            ``twist`` (the axis point's velocity is v₀ + ω × d·x̂).

        Returns
        -------
        ndarray, shape (B, 6) or (6,)
            ``[Fx, Fy, Fz, Tx, Ty, Tz]``, N and N·m, always finite; NaN rows for refused frames
            when ``on_insufficient="nan"`` (then ``last_valid`` is False).

        Raises
        ------
        EstimatorInputError
            A frame has too few measured points, is not a plausible measurement of the cable, or
            its estimate is not finite (default mode).
        DataError
            Wrong dtype or shape, an infinite value, bad times or twist.
        """
        p = self._points("positions", positions, (2, 3))
        single = p.ndim == 2
        p = p[None] if single else p
        seq = velocities is None and len(p) > 1
        tw = self._twist_for(twist, None if single else len(p), derive=seq)
        tw = None if tw is None else (tw[None] if single else tw)
        ax = self._axis_for(orientation, None if single else len(p))
        ax = None if ax is None else (ax[None] if single else ax)
        pm = ~np.isnan(p).any(axis=-1)
        if seq:
            w = self._predict_sequence(p, pm, times, tw, ax)
            return w[0] if single else w
        if ax is not None and velocities is not None and tw is None:
            raise DataError(
                "this run has the tool axis: with velocities given, pass twist=[v; ω] too (the "
                "axis point moves with v₀ + ω × d·x̂)"
            )
        if velocities is None:
            v = np.zeros_like(p)
        else:
            v = self._points("velocities", velocities, (2,) if single else (3,))
            v = v[None] if single else v
            if v.shape != p.shape:
                raise DataError(f"velocities {v.shape} must match positions {p.shape}")
        vm = ~np.isnan(v).any(axis=-1)
        usable = self._screen(p, pm, "predict") & self.path.usable(vm)
        if not usable.all() and self.on_insufficient == "raise":
            raise EstimatorInputError("predict: a frame has too few measured velocities")
        pf, vf = fill_frames(p, pm, self._arc)[usable], fill_frames(v, vm, self._arc)[usable]
        if tw is not None and self.path.gripper_velocity != "difference":
            vf[:, 0] = tw[usable, :3]
        if ax is not None:  # the axis point moves with v₀ + ω × d·x̂ (no twist: at rest)
            d, om = self.path.tool_length, None if tw is None else tw[usable, 3:]
            a = axis_point(pf[:, 0], ax[usable], d)
            pf, vf = insert(pf, vf, a, axis_velocity(vf[:, 0], ax[usable], d, om))
        if (np.abs(vf) > SPEED_LIMIT).any():
            raise EstimatorInputError(f"predict: velocities given: {TOO_FAST}")
        if self.history > 1:
            pf, vf = self.path.windows(pf, vf, pad=True)
        w = self._wrench(pf, vf) if usable.any() else np.empty((0, 6))
        out = self._checked(w, usable, "predict")
        return out[0] if single else out

    def _predict_sequence(
        self,
        p: np.ndarray,
        pm: np.ndarray,
        times: Any,
        tw: np.ndarray | None,
        ax: np.ndarray | None = None,
    ) -> np.ndarray:
        if times is None:
            t = np.arange(len(p)) * self.dt
        else:
            t = real_array("times", times)
            if t.shape != (len(p),) or not np.isfinite(t).all() or not (np.diff(t) > 0).all():
                raise DataError(f"times must be finite and increasing, shape ({len(p)},) s")
        usable = self._screen(p, pm, "predict")
        pf, vf = self.path.states(p, t, tw, keep=usable, axis=ax)
        fast = (np.abs(vf) > SPEED_LIMIT).any(axis=(-1, -2))
        if fast.any():
            if self.on_insufficient == "raise":
                raise EstimatorInputError(f"predict: {int(fast.sum())} frame(s): {TOO_FAST}")
            usable[np.flatnonzero(usable)[fast]] = False
            pf, vf = pf[~fast], vf[~fast]
        tk = t[usable]
        if self.history > 1:
            err = lag_error(tk, lag_indices(tk, self.dt, self.history), self.dt)
            warn_unmatched_history(self.history, self.dt, float(err.max(initial=0.0)), "predict")
        pf, vf = self.path.windows(pf, vf, pad=True, times=tk)
        w = self._wrench(pf, vf) if usable.any() else np.empty((0, 6))
        return self._checked(w, usable, "predict")

    def decouple(
        self,
        measured_wrench: Any,
        positions: Any,
        velocities: Any = None,
        *,
        times: Any = None,
        twist: Any = None,
        orientation: Any = None,
    ) -> np.ndarray:
        """Manipulation wrench = measured − cable effect.

        Parameters
        ----------
        measured_wrench : array_like, shape (B, 6) or (6,)
            Wrench measured at the gripper clamp, same frame and reference point as the
            estimate (world frame, torque about the clamp origin), N and N·m; real and finite.
        positions, velocities, times, twist, orientation
            As for :meth:`predict`.

        Returns
        -------
        ndarray, shape of ``measured_wrench``
        """
        w = real_array("measured_wrench", measured_wrench)
        if not np.all(np.isfinite(w)):
            raise DataError("measured_wrench must be finite")
        want = (6,) if np.ndim(positions) == 2 else (np.shape(positions)[0], 6)
        if w.shape != want:
            raise DataError(f"measured_wrench {w.shape} must match the estimate {want}")
        return w - self.predict(
            positions, velocities, times=times, twist=twist, orientation=orientation
        )

"""The real-time cable effect estimator: feature points in, cable wrench on the gripper out.

See docs/estimator.md for the API, the streaming semantics and the failure modes.
"""

from __future__ import annotations

import copy
import math
from collections import deque
from pathlib import Path
from typing import Any, Literal

import numpy as np

from cablefx.config.errors import ConfigError, DataError
from cablefx.estimator.features import FILL_TAU, RIGID
from cablefx.estimator.run_config import read_run_config
from cablefx.representation import (
    MissingPointFiller,
    features_to_reference,
    get,
    interpolation_weights,
    wrench_from_reference,
)
from cablefx.representation.features import GatherEncoder

#: Fewest measured points of a frame that is still trusted (besides: not both ends missing).
DEFAULT_MIN_POINTS = 3
OnInsufficient = Literal["raise", "nan"]


class EstimatorInputError(DataError):
    """Too many feature points are missing for a trustworthy estimate."""


class CableEffectEstimator:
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
        Frames per sample (> 1 only for ``efm_seq``).
    dt : float
        Frame period the model was trained at, s.
    cable_length : float
        Length of the trained cable L0, m.
    length : float
        Length of the cable being estimated L1, m (``cable_length`` unless rescaled).
    last_valid : bool
        Whether the last ``predict`` / ``step`` had enough points for every frame.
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
        self._arc = np.asarray(self.node_indices, dtype=float)
        self._session = onnx_session
        self._torch = model.export_module() if hasattr(model, "export_module") else None
        self._init_fast_path()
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

        Only ``config.json``, ``feature_config.json`` (JSON), ``model/`` (JSON + safetensors,
        through ``cablefx.models.load``) and, with ``onnx=True``, ``model.onnx`` (a protobuf
        graph run by ONNX Runtime) are read; nothing from the directory is executed.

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
        from cablefx.estimator.training import FEATURES_FILE
        from cablefx.models import load as load_model
        from cablefx.representation import FeatureConfig

        run = Path(run_dir)
        cfg = read_run_config(run)
        fc = FeatureConfig.load(run / FEATURES_FILE)
        if list(fc.node_indices) != list(cfg["node_indices"]):
            raise ConfigError(f"{run}: feature_config.json and config.json name different nodes")
        model = load_model(run / "model")
        if list(getattr(model, "input_shape_", ())) != list(cfg.get("input_shape", [])):
            raise ConfigError(f"{run}: the model's input shape disagrees with config.json")
        session = None
        if onnx:
            from cablefx.models.onnx_export import onnx_session

            path = run / "model.onnx"
            if not path.is_file():
                raise ConfigError(f"{path} not found; run `cablefx export --run {run} --onnx`")
            session = onnx_session(path, threads=1)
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

    def _init_fast_path(self) -> None:
        """Precompute what every call would otherwise rebuild (see docs/estimator.md).

        The representation becomes two index maps into the flat state ``[p, v, 0]``
        (``GatherEncoder``; None when it is not of that form, then ``transform`` runs). Batch-1
        calls encode into its fixed float32 buffer, which the torch input views and ONNX
        Runtime reads through an IOBinding: one estimator serves one thread at a time.
        """
        m = self.n_points
        state = (self.history, m, 3) if self._rep.needs_history else (m, 3)
        self._frame_shape = (m, 3)
        self._enc = GatherEncoder.build(self._rep.transform, state)
        self._bound = self._xt1 = None
        if self._enc is not None and self._session is not None:
            from cablefx.models.onnx_export import BoundSession

            self._bound = BoundSession(self._session, self._enc.x1)
        elif self._enc is not None and self._torch is not None:
            import torch

            self._xt1 = torch.from_numpy(self._enc.x1)

    def with_length(self, length: float) -> CableEffectEstimator:
        """A copy for a cable of length ``length`` (m), by the length scaling of Eq. 5."""
        other = copy.copy(self)
        other._set_length(length)
        other.reset()
        return other

    # Input checks ----------------------------------------------------------------------------
    def _points(self, name: str, a: Any, ndims: tuple[int, ...]) -> np.ndarray:
        try:
            arr = np.asarray(a, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise DataError(f"{name} must be a numeric array: {exc}") from None
        m = self.n_points
        if arr.ndim not in ndims or arr.shape[-2:] != (m, 3):
            want = " or ".join("(m, 3)" if n == 2 else "(B, m, 3)" for n in ndims)
            raise DataError(f"{name} must be shaped {want} with m = {m}, got shape {arr.shape}")
        if np.isinf(arr).any():
            where = tuple(int(i) for i in np.argwhere(np.isinf(arr))[0])
            raise DataError(f"{name} holds an infinite value at index {where} (NaN = missing)")
        return arr

    def _usable(self, measured: np.ndarray) -> np.ndarray:
        """(…, m) measured mask → (…) whether the frame is trusted."""
        ends = measured[..., 0] | measured[..., -1]
        return (measured.sum(axis=-1) >= self.min_points) & ends

    def _all_valid(self, n: int) -> None:
        """What :meth:`_insufficient` records for ``n`` frames that all have every point."""
        self.last_valid = True
        self.last_valid_mask = np.ones(n, dtype=bool)

    def _insufficient(self, usable: np.ndarray, what: str) -> None:
        self.last_valid = bool(usable.all())
        self.last_valid_mask = usable.copy()
        if not self.last_valid and self.on_insufficient == "raise":
            first = int(np.argmin(usable))
            raise EstimatorInputError(
                f"{what}: {int((~usable).sum())} frame(s) (first: {first}) have fewer than "
                f"{self.min_points} of {self.n_points} feature points measured or both cable ends "
                "missing; the estimate would be a guess (on_insufficient='nan' returns NaN instead)"
            )

    def _fill_frames(self, a: np.ndarray, measured: np.ndarray) -> np.ndarray:
        """Pure Bézier fill (μ = 0) of independent frames (B, m, 3); unusable rows left as 0."""
        if measured.all():
            return a.copy()
        out = np.where(measured[..., None], a, 0.0)
        patterns, inverse = np.unique(measured, axis=0, return_inverse=True)
        for k, pat in enumerate(patterns):
            if pat.all() or pat.sum() < 2:
                continue
            rows = np.flatnonzero(inverse.reshape(-1) == k)
            out[rows] = interpolation_weights(pat, self._arc) @ out[rows]
        return out

    # Core ------------------------------------------------------------------------------------
    def _windows(self, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, m, 3) sequence → (B, T, m, 3) histories, padded with the first frame."""
        t = self.history
        idx = np.clip(np.arange(len(p))[:, None] - (t - 1) + np.arange(t), 0, None)
        return p[idx], v[idx]

    def _wrench(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Filled states (B, m, 3) or (B, T, m, 3) → wrench (B, 6), length scaling included."""
        if self._lam != 1.0:
            # About the fixed clamp (the last point), which the similarity leaves in place.
            c = p[..., -1:, :]
            p0, v = features_to_reference(p - c, v, self._lam, None, self.velocity_exponent)
            p = p0 + c
        if self._enc is not None and len(p) == 1:
            w = self._infer1(p, v)
        else:
            w = self._infer(self._encode(p, v))
        return w if self._lam == 1.0 else wrench_from_reference(w, self._lam)

    def _encode(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """States (B, m, 3) or (B, T, m, 3), m and m/s → model input, float32 (B, *shape)."""
        if self._enc is None:
            return np.ascontiguousarray(self._rep.transform(p, v), dtype=np.float32)
        return self._enc.encode(p, v)

    def _infer(self, X: np.ndarray) -> np.ndarray:
        """Model input, float32 (B, *shape) → wrench (B, 6), float64."""
        if self._session is not None:
            return self._session.run(None, {"features": X})[0].astype(np.float64)
        if self._torch is not None:
            import torch

            with torch.inference_mode():
                return self._torch(torch.from_numpy(X)).numpy().astype(np.float64)
        return self.model.predict(X)

    def _infer1(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:meth:`_infer` of one state (1, m, 3) or (1, T, m, 3), in the preallocated buffers."""
        x1 = self._enc.encode1(p, v)
        if self._bound is not None:
            return self._bound.run().astype(np.float64)
        if self._xt1 is not None:
            import torch

            with torch.inference_mode():
                return self._torch(self._xt1).numpy().astype(np.float64)
        return self.model.predict(x1)

    def _scatter(self, usable: np.ndarray, w: np.ndarray) -> np.ndarray:
        out = np.full((len(usable), 6), np.nan)
        out[usable] = w
        return out

    def predict(self, positions: Any, velocities: Any = None) -> np.ndarray:
        """Cable wrench for feature-point states.

        Parameters
        ----------
        positions : array_like, shape (B, m, 3) or (m, 3)
            Feature points, world frame, m; NaN marks a missing point.
        velocities : array_like, same shape, optional
            m/s. Given: every frame is independent, and missing points (of positions or
            velocities) are filled by the Bézier of Eq. 4 with μ = 0. None: a single frame gets
            zero velocity (right at rest, wrong in motion); a batch is read as consecutive frames
            ``dt`` apart, exactly as :meth:`step` would see them from a fresh start (backward
            differences, the first frame's velocity 0, Eq. 4 hold of lost points).
            With ``history > 1`` a batch is always a time sequence; earlier history is the
            first frame repeated.

        Returns
        -------
        ndarray, shape (B, 6) or (6,)
            ``[Fx, Fy, Fz, Tx, Ty, Tz]``, N and N·m; NaN rows for unusable frames when
            ``on_insufficient="nan"`` (then ``last_valid`` is False).

        Raises
        ------
        EstimatorInputError
            A frame has too few measured points (default mode).
        DataError
            Wrong shape, or an infinite value.
        """
        p = self._points("positions", positions, (2, 3))
        single = p.ndim == 2
        p = p[None] if single else p
        # _points rejected inf, so finite means "no NaN": no masks to build in the usual case.
        full = bool(np.isfinite(p).all())
        pm = np.ones(p.shape[:-1], dtype=bool) if full else ~np.isnan(p).any(axis=-1)
        if velocities is None and len(p) > 1:
            w = self._predict_sequence(p, pm)
            return w[0] if single else w
        if velocities is None:
            v = np.zeros_like(p)
        else:
            v = self._points("velocities", velocities, (2,) if single else (3,))
            v = v[None] if single else v
            if v.shape != p.shape:
                raise DataError(f"velocities {v.shape} must match positions {p.shape}")
            full = full and bool(np.isfinite(v).all())
        usable = None
        if full:
            # Nothing missing: every frame is usable and the Eq. 4 fill is the identity.
            self._all_valid(len(p))
            pf, vf = p, v
        else:
            vm = np.ones_like(pm) if velocities is None else ~np.isnan(v).any(axis=-1)
            usable = self._usable(pm) & self._usable(vm)
            self._insufficient(usable, "predict")
            pf, vf = self._fill_frames(p, pm)[usable], self._fill_frames(v, vm)[usable]
        if self.history > 1:
            pf, vf = self._windows(pf, vf)
        if usable is None:
            w = self._wrench(pf, vf)
        else:
            w = self._scatter(usable, self._wrench(pf, vf) if usable.any() else np.empty((0, 6)))
        return w[0] if single else w

    def _predict_sequence(self, p: np.ndarray, pm: np.ndarray) -> np.ndarray:
        usable = self._usable(pm)
        self._insufficient(usable, "predict")
        if pm.all():
            v = np.zeros_like(p)
            v[1:] = np.diff(p, axis=0) / self.dt
            pf, vf = p, v
        else:
            # Lost points need the online hold of Eq. 4: run a fresh streaming filler.
            filler = self._new_filler()
            rows = np.flatnonzero(usable)
            states = [filler.update(p[i], t=i * self.dt) for i in rows]
            pf = np.array([s[0] for s in states]).reshape(-1, self.n_points, 3)
            vf = np.array([s[1] for s in states]).reshape(-1, self.n_points, 3)
        if pm.all():
            pf, vf = pf[usable], vf[usable]
        if self.history > 1:
            pf, vf = self._windows(pf, vf)
        return self._scatter(usable, self._wrench(pf, vf) if usable.any() else np.empty((0, 6)))

    # Streaming -------------------------------------------------------------------------------
    def _new_filler(self) -> MissingPointFiller:
        return MissingPointFiller(self.n_points, self.dt, tau=self.tau, arc=self._arc)

    def reset(self) -> None:
        """Forget the stream (a new episode): filler memory, velocities, history."""
        self._filler = self._new_filler()
        self._hist: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=self.history)

    def step(self, t: float, positions: Any) -> np.ndarray:
        """Streaming estimate, one call per measurement.

        Parameters
        ----------
        t : float
            Measurement time, s, increasing (the Eq. 4 hold of a lost point decays with the
            time since its last measurement).
        positions : array_like, shape (m, 3)
            Feature points, world frame, m; NaN marks a missing point.

        Returns
        -------
        ndarray, shape (6,)
            ``[F, T]``, N and N·m. Velocities are backward differences at the run's ``dt``
            (zero on the first frame); before ``history`` frames were seen the history is
            padded with the first frame. An unusable frame raises ``EstimatorInputError``
            (or gives NaN, ``on_insufficient="nan"``) and leaves the stream state untouched.
        """
        p, complete = self._frame(positions)
        if not isinstance(t, (int, float, np.floating, np.integer)) or not math.isfinite(t):
            raise DataError(f"t must be a finite time in s, got {t!r}")
        if complete:
            # Every point measured (the usual case): the frame is usable and Eq. 4 is the
            # identity, so the filler only records the frame and differences the velocity.
            self._all_valid(1)
            pf, vf = self._filler._update_measured(p, float(t))
        else:
            usable = self._usable(~np.isnan(p).any(axis=-1))[None]
            self._insufficient(usable, f"step at t={t} s")
            if not usable[0]:
                return np.full(6, np.nan)
            pf, vf = self._filler.update(p, t=float(t))
        self._hist.append((pf, vf))
        if self.history == 1:
            return self._wrench(pf[None], vf[None])[0]
        frames = list(self._hist)
        frames = [frames[0]] * (self.history - len(frames)) + frames
        hp = np.stack([f[0] for f in frames])
        hv = np.stack([f[1] for f in frames])
        return self._wrench(hp[None], hv[None])[0]

    def _frame(self, positions: Any) -> tuple[np.ndarray, bool]:
        """One frame as float64 (m, 3) and whether every point is measured: :meth:`_points`,
        with one finiteness pass in the usual case and the precise checks only on failure."""
        if type(positions) is np.ndarray and positions.dtype == np.float64:
            p = positions
        else:
            try:
                p = np.asarray(positions, dtype=np.float64)
            except (TypeError, ValueError):
                p = None
        if p is not None and p.shape == self._frame_shape:
            if np.isfinite(p).all():
                return p, True
            if not np.isinf(p).any():
                return p, False  # NaN only: missing points
        p = self._points("positions", positions, (2,))  # raises the precise error
        return p, bool(np.isfinite(p).all())

    def decouple(self, measured_wrench: Any, positions: Any, velocities: Any = None) -> np.ndarray:
        """Manipulation wrench = measured − cable effect.

        Parameters
        ----------
        measured_wrench : array_like, shape (B, 6) or (6,)
            Wrench measured at the gripper clamp, same frame and reference point as the
            estimate (world frame, torque about the clamp origin), N and N·m.
        positions, velocities
            As for :meth:`predict`.

        Returns
        -------
        ndarray, shape of ``measured_wrench``
        """
        w = np.asarray(measured_wrench, dtype=np.float64)
        cable = self.predict(positions, velocities)
        if w.shape != cable.shape:
            raise DataError(f"measured_wrench {w.shape} must match the estimate {cable.shape}")
        if not np.all(np.isfinite(w)):
            raise DataError("measured_wrench must be finite")
        return w - cable

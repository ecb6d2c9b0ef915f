"""A run's model behind one call: filled states in, wrench out, with the batch-1 fast path.

The estimator (``estimator.py``) owns the checks, the stream and the length scaling; this
module only turns filled states into the model's input and runs the model (torch module, ONNX
Runtime session or the model's own ``predict``), see docs/estimator.md, "Latency".
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cablefx.estimator.validation import finite32
from cablefx.representation.features import GatherEncoder


class ModelRunner:
    """Filled feature states → wrench of one run's model.

    Precomputes what every call would otherwise rebuild: the representation becomes two index
    maps into the flat state ``[p, v, 0]`` (``GatherEncoder``; None when it is not of that form,
    then ``transform`` runs). Batch-1 calls encode into its fixed float32 buffer, which the
    torch input views and ONNX Runtime reads through an IOBinding, so one runner serves one
    thread at a time.

    Parameters
    ----------
    model : fitted cablefx model
    rep : Representation
        The run's representation (``cablefx.representation.get``).
    state_shape : tuple of int
        One sample's state, ``(m, 3)`` or ``(history, m, 3)``.
    session : onnxruntime.InferenceSession, optional
        Run this exported graph instead of the torch module.
    """

    def __init__(
        self, model: Any, rep: Any, state_shape: tuple[int, ...], session: Any = None
    ) -> None:
        self.model = model
        self.rep = rep
        self.session = session
        self.torch = model.export_module() if hasattr(model, "export_module") else None
        self.enc = GatherEncoder.build(rep.transform, state_shape)
        self.bound = self.xt1 = None
        if self.enc is not None and session is not None:
            from cablefx.models.onnx_export import BoundSession

            self.bound = BoundSession(session, self.enc.x1)
        elif self.enc is not None and self.torch is not None:
            import torch

            self.xt1 = torch.from_numpy(self.enc.x1)

    def __call__(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """States (B, m, 3) or (B, T, m, 3), m and m/s → wrench (B, 6), N and N·m, float64."""
        if self.enc is not None and len(p) == 1:
            return self.infer1(p, v)
        return self.infer(self.encode(p, v))

    def encode(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """States → model input, float32 (B, *input_shape); a non-finite input is refused."""
        if self.enc is None:
            return finite32(np.ascontiguousarray(self.rep.transform(p, v), dtype=np.float32))
        return finite32(self.enc.encode(p, v))

    def infer(self, X: np.ndarray) -> np.ndarray:
        """Model input, float32 (B, *input_shape) → wrench (B, 6), float64."""
        if self.session is not None:
            return self.session.run(None, {"features": X})[0].astype(np.float64)
        if self.torch is not None:
            import torch

            with torch.inference_mode():
                return self.torch(torch.from_numpy(X)).numpy().astype(np.float64)
        return self.model.predict(X)

    def infer1(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:meth:`infer` of one state (1, m, 3) or (1, T, m, 3), in the preallocated buffers."""
        # No finiteness pass here: every caller hands finite states bounded by the plausibility
        # and speed limits, whose gathers and differences cannot overflow float32; the
        # estimator checks the output instead.
        x1 = self.enc.encode1(p, v)
        if self.bound is not None:
            return self.bound.run().astype(np.float64)
        if self.xt1 is not None:
            import torch

            with torch.inference_mode():
                return self.torch(self.xt1).numpy().astype(np.float64)
        return self.model.predict(x1)

"""ONNX export, checked against the model with ONNX Runtime.

The graph takes raw features, float32, shape (N, *input_shape_) with a dynamic N, and
returns the wrench (N, 6) in N and N·m: input standardization and the torque un-scaling
are inside it, so its output is ``model.predict``'s.
"""

from __future__ import annotations

import copy
import io
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.utils.validation import check_is_fitted

from .base import CableEffectModel, ExportError, as_features

INPUT_NAME = "features"
OUTPUT_NAME = "wrench"
OPSET = 17


def _linear_graph(model: CableEffectModel) -> bytes:
    """An affine model as Flatten → (Sub → Gemm): mirrors the float64 predict in float32."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    offset = getattr(model, "x_mean_", None)
    if offset is not None:
        # Centre first, as sklearn's PLSR does: subtracting before the matmul keeps the
        # float32 rounding small for inputs far from zero.
        W, b = model.coef_.T, model.intercept_
    else:
        W, b = model.affine()
    nodes = [helper.make_node("Flatten", [INPUT_NAME], ["flat"], axis=1)]
    inits = [numpy_helper.from_array(b.astype(np.float32), "b")]
    src = "flat"
    if offset is not None:
        inits.append(numpy_helper.from_array(offset.astype(np.float32), "x_mean"))
        nodes.append(helper.make_node("Sub", ["flat", "x_mean"], ["centred"]))
        src = "centred"
    inits.append(numpy_helper.from_array(W.astype(np.float32), "W"))
    nodes.append(helper.make_node("Gemm", [src, "W", "b"], [OUTPUT_NAME]))
    graph = helper.make_graph(
        nodes,
        f"cablefx_{model.name}",
        [helper.make_tensor_value_info(INPUT_NAME, TensorProto.FLOAT, ["N", *model.input_shape_])],
        [helper.make_tensor_value_info(OUTPUT_NAME, TensorProto.FLOAT, ["N", 6])],
        initializer=inits,
    )
    proto = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)])
    proto.ir_version = min(proto.ir_version, 8)  # loadable by older ONNX Runtimes too
    onnx.checker.check_model(proto)
    return proto.SerializeToString()


def _torch_graph(model: CableEffectModel, sample: np.ndarray) -> bytes:
    import torch

    # A copy, so that exporting never moves the fitted model off its device.
    module = copy.deepcopy(model.export_module()).cpu().eval()
    x = torch.as_tensor(sample[:1], dtype=torch.float32)
    buf = io.BytesIO()
    with warnings.catch_warnings():
        # The TorchScript exporter is used on purpose: the dynamo one needs onnxscript,
        # which is not a dependency. Its deprecation and LSTM batch warnings are expected.
        warnings.simplefilter("ignore")
        torch.onnx.export(
            module,
            (x,),
            buf,
            dynamo=False,
            input_names=[INPUT_NAME],
            output_names=[OUTPUT_NAME],
            dynamic_axes={INPUT_NAME: {0: "N"}, OUTPUT_NAME: {0: "N"}},
            opset_version=OPSET,
        )
    return buf.getvalue()


def onnx_session(path_or_bytes: str | Path | bytes, threads: int = 1) -> Any:
    """An ONNX Runtime CPU session with ``threads`` intra-op threads (1 = real-time use).

    Graph optimisations are all on (constant folding, batch norm folded into the convolutions,
    fused activations, x86 blocked layouts) and nodes run sequentially: a batch-1 graph has no
    parallel branches worth a thread pool.
    """
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    src = path_or_bytes if isinstance(path_or_bytes, bytes) else str(path_or_bytes)
    return ort.InferenceSession(src, sess_options=opts, providers=["CPUExecutionProvider"])


def export_onnx(
    model: CableEffectModel, path: str | Path, sample_X: Any, atol: float = 1e-5
) -> Path:
    """Write ``model`` as ONNX and check it reproduces ``model.predict`` on ``sample_X``.

    Parameters
    ----------
    model : CableEffectModel
        A fitted model (any registered kind: networks through torch.onnx, ``rigid`` and
        ``plsr`` as their affine map).
    path : str or Path
        Output ``.onnx`` file.
    sample_X : array_like, shape (N, ...)
        Inputs to check on, as ``predict`` takes them (bilstm's flat form is reshaped).
    atol : float
        Largest allowed absolute difference, N or N·m.

    Returns
    -------
    Path
        ``path``, written only when the check passed.

    Raises
    ------
    ExportError
        ONNX Runtime's output differs from ``predict`` by more than ``atol``.
    """
    check_is_fitted(model, "input_shape_")
    X = model._check_input_shape(as_features(sample_X, "sample_X"), fitting=False)
    expected = model.predict(X)
    if hasattr(model, "export_module"):
        data = _torch_graph(model, X)
    elif hasattr(model, "affine"):
        data = _linear_graph(model)
    else:
        raise ExportError(f"no ONNX export for model {model.name!r}")
    got = onnx_session(data).run(None, {INPUT_NAME: X.astype(np.float32)})[0]
    diff = float(np.max(np.abs(got.astype(np.float64) - expected)))
    if not diff <= atol:
        raise ExportError(
            f"ONNX Runtime output differs from {model.name}.predict by {diff:.3g} > {atol:g}"
        )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


class BoundSession:
    """Batch-1 ONNX Runtime calls on fixed buffers: ``run`` without per-call allocations.

    An IOBinding points the session's input at ``x`` and its output at :attr:`out`, so a call
    neither builds an input dict and OrtValue nor allocates and converts the output. Write the
    next input into ``x`` in place, then call :meth:`run`.

    Parameters
    ----------
    session : onnxruntime.InferenceSession
        A CPU session of a cablefx graph (one input, one (N, 6) output).
    x : ndarray, float32, C-contiguous, shape (N, *input_shape)
        The input buffer, kept alive here; its address must not change.

    Attributes
    ----------
    out : ndarray, float32, shape (N, 6)
        The output buffer, overwritten by every :meth:`run` (N and N·m).
    """

    def __init__(self, session: Any, x: np.ndarray) -> None:
        if x.dtype != np.float32 or not x.flags.c_contiguous:
            raise ExportError("the bound input must be a C-contiguous float32 array")
        self.session, self.x = session, x
        self.out = np.zeros((x.shape[0], 6), dtype=np.float32)
        self._binding = session.io_binding()
        self._binding.bind_input(
            session.get_inputs()[0].name, "cpu", 0, np.float32, list(x.shape), x.ctypes.data
        )
        self._binding.bind_output(
            session.get_outputs()[0].name, "cpu", 0, np.float32, list(self.out.shape),
            self.out.ctypes.data,
        )  # fmt: skip

    def run(self) -> np.ndarray:
        """Run the graph on the current contents of ``x``; returns :attr:`out` (not a copy)."""
        self.session.run_with_iobinding(self._binding)
        return self.out

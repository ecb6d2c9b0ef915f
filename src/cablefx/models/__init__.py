"""Cable effect models: encoded cable features → wrench on the gripper clamp.

>>> from cablefx import models
>>> m = models.make("rcen", max_epochs=50).fit(X, y, X_val, y_val)   # doctest: +SKIP
>>> m.save("run/model"); m2 = models.load("run/model")               # doctest: +SKIP
>>> models.register_model("mine", MyModel)   # a user model: docs/models.md  # doctest: +SKIP

Importing this package is cheap: torch is imported only when a network is made or loaded,
scikit-learn only when a model is.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from cablefx.lazy import lazy_getattr

from . import metrics
from .registry import available, make, model_class, register_model, unregister_model

if TYPE_CHECKING:
    from .base import CableEffectModel

_LAZY = {
    "CableEffectModel": "cablefx.models.base",
    "ModelFormatError": "cablefx.models.base",
    "ExportError": "cablefx.models.base",
    "RigidPayloadModel": "cablefx.models.linear",
    "PLSRModel": "cablefx.models.linear",
    "MLPModel": "cablefx.models.neural",
    "CNNModel": "cablefx.models.neural",
    "BiLSTMModel": "cablefx.models.neural",
    "RCENModel": "cablefx.models.neural",
    "TrainConfig": "cablefx.models.trainer",
    "TrainingConfig": "cablefx.models.configuration",
    "MLPConfig": "cablefx.models.configuration",
    "CNNConfig": "cablefx.models.configuration",
    "BiLSTMConfig": "cablefx.models.configuration",
    "RCENConfig": "cablefx.models.configuration",
    "check_model": "cablefx.models.checks",
}


def load(directory: str | Path) -> CableEffectModel:
    """Load a model saved with ``model.save(directory)``; never executes code from it.

    Raises ``ModelFormatError`` (a ``ConfigError``) on anything malformed.
    """
    from .persistence import load_model

    return load_model(directory)


def export_onnx(
    model: CableEffectModel, path: str | Path, sample_X: Any, atol: float = 1e-5
) -> Path:
    """Write ``model`` to ONNX at ``path``, checked against ``predict`` on ``sample_X``.

    See ``cablefx.models.onnx_export.export_onnx``.
    """
    from .onnx_export import export_onnx as _export

    return _export(model, path, sample_X, atol)


__getattr__ = lazy_getattr(__name__, _LAZY)


__all__ = [
    "available",
    "export_onnx",
    "load",
    "make",
    "metrics",
    "model_class",
    "register_model",
    "unregister_model",
    *_LAZY,
]

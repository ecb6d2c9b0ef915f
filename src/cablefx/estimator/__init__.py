"""The training pipeline, evaluation and the real-time cable effect estimator.

``CableEffectEstimator`` is imported lazily (it pulls in the representation package only);
``train`` and ``evaluate`` import torch when called.
"""

from __future__ import annotations

from .estimator import CableEffectEstimator, EstimatorInputError
from .features import build_xy
from .run_config import read_run_config

__all__ = [
    "CableEffectEstimator",
    "EstimatorInputError",
    "build_xy",
    "evaluate",
    "read_run_config",
    "train",
]


def __getattr__(name: str):
    if name == "train":
        from .training import train

        return train
    if name == "evaluate":
        from .evaluate import evaluate

        return evaluate
    raise AttributeError(f"module 'cablefx.estimator' has no attribute {name!r}")

"""The reproduction report (``results/report.md`` and self-contained ``results/report.html``)
and the README's generated results block.

Names load their module when first used, so that ``python -m cablefx.report.readme`` runs clean.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "StageView": "cablefx.report.collect",
    "Table": "cablefx.report.collect",
    "build_report": "cablefx.report.render",
    "report_stage": "cablefx.report.stage",
    "reproduce": "cablefx.report.stage",
    "update_readme": "cablefx.report.readme",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cablefx.report' has no attribute {name!r}")


__all__ = sorted(_LAZY)

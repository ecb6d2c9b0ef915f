"""The reproduction report (``results/report.md`` and self-contained ``results/report.html``)
and the README's generated results block.

Names load their module when first used, so that ``python -m cablefx.report.readme`` runs clean.
"""

from __future__ import annotations

from cablefx.lazy import lazy_getattr

_LAZY = {
    "StageView": "cablefx.report.collect",
    "Table": "cablefx.report.collect",
    "build_report": "cablefx.report.render",
    "report_stage": "cablefx.report.stage",
    "reproduce": "cablefx.report.stage",
    "update_readme": "cablefx.report.readme",
}


__getattr__ = lazy_getattr(__name__, _LAZY)


__all__ = sorted(_LAZY)

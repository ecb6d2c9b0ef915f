"""The reproduction report (``results/report.md`` and self-contained ``results/report.html``)
and the README's generated results block."""

from cablefx.report.collect import StageView, Table, collect
from cablefx.report.readme import update_readme
from cablefx.report.render import build_report

__all__ = ["StageView", "Table", "build_report", "collect", "update_readme"]

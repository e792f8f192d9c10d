"""One shareable page of an analysis or a sweep: a self-contained, offline HTML report.

The page holds the study's resolved tables, the headline numbers, the warnings, every figure of
``flexpin run --plots`` (PNG, base64 inline), the links' and joints' tables and the animation of
``flexpin animate`` (its offline meshcat page inside an ``<iframe srcdoc>``). It loads nothing, and
every string of the user's data is HTML-escaped (:mod:`flexpin.reports.page`).

Other tools add their own parts: build :class:`Section` objects (paragraphs, items, :class:`Table`,
:class:`Image`, :class:`Embed`) and pass them as ``report(subject, path, sections=[...])``, or lay out
a page of sections alone with :func:`page_html`. The package's name is plural so that
``flexpin.report`` stays the function.
"""

from flexpin.reports.page import CSP, Embed, Image, Section, Table, image, page_html
from flexpin.reports.sections import ANIMATION_BUDGET_BYTES, result_sections, study_section, sweep_sections
from flexpin.reports.write import report, report_html

__all__ = [
    "ANIMATION_BUDGET_BYTES",
    "CSP",
    "Embed",
    "Image",
    "Section",
    "Table",
    "image",
    "page_html",
    "report",
    "report_html",
    "result_sections",
    "study_section",
    "sweep_sections",
]

"""The report of a study, a result or a sweep: :func:`report_html` (text) and :func:`report` (a file)."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from flexpin.analysis.pipeline import analyze
from flexpin.analysis.result import Result
from flexpin.errors import UsageError, short_text
from flexpin.io import OutputSet
from flexpin.reports.page import Section, page_html
from flexpin.reports.sections import result_sections, study_section, sweep_sections
from flexpin.study.spec import Study
from flexpin.viz.data import check_playback

__all__ = ["report", "report_html"]


def _subject_sections(
    subject: Any, scale: float, animation: bool, title: str | None, study: Study | None
) -> tuple[str, list[Section]]:
    """(title, sections) of a study, a result or a sweep."""
    if isinstance(subject, Study):
        result = analyze(subject)
        name = Path(str(subject.path)).name if subject.path else "seed circle (embedded)"
        own = result_sections(
            result,
            study_path=subject.path,
            overrides=subject.overrides,
            scale=scale,
            animation=animation,
            title=name,
        )
        return title or f"flexpin report: {name}", own
    if isinstance(subject, Result):
        return title or "flexpin report", result_sections(subject, scale=scale, animation=animation)
    if isinstance(subject, Mapping):
        own = sweep_sections(subject)
        source = study.path if study is not None else subject.get("study")
        if study is not None:
            overrides = subject.get("overrides") or study.overrides
            own.append(study_section(study.resolved(), study.path, overrides))
        name = Path(str(source)).name if source else "seed circle (embedded)"
        return title or f"flexpin sweep report: {name}", own
    raise UsageError(
        "report: expected a flexpin.Study, a flexpin.Result or a sweep (flexpin.sweep/1), "
        f"got {type(subject).__name__}"
    )


def report_html(
    subject: Any,
    *,
    sections: Iterable[Section] = (),
    title: str | None = None,
    scale: float = 100.0,
    animation: bool = True,
    study: Study | None = None,
) -> str:
    """The report of a study (analysed here), a result or a sweep, as HTML text.

    Args:
        subject: A :class:`flexpin.Study`, a :class:`flexpin.Result`, or a sweep's content
            (:func:`flexpin.sweep.run_sweep`'s ``flexpin.sweep/1`` dict).
        sections: More sections, added after the subject's own.
        title: The page title (default: from the study).
        scale: Magnification of the deflection in the path figure and the animation.
        animation: Embed the animation (a study or a result with its flexible part).
        study: For a sweep: the study it started from, whose tables the report shows.

    Returns:
        The HTML text.

    Raises:
        UsageError: A subject or a section of the wrong kind.
    """
    scale, _ = check_playback(scale, 1.0)
    if title is not None and not isinstance(title, str):
        raise UsageError(f"report: title must be a string, got {short_text(title)}")
    if study is not None and not isinstance(study, Study):
        raise UsageError(f"report: study must be a flexpin.Study, got {type(study).__name__}")
    name, own = _subject_sections(subject, scale, animation, title, study)
    return page_html(name, [*own, *sections])


def report(
    subject: Any,
    path: str | os.PathLike[str],
    *,
    sections: Iterable[Section] = (),
    title: str | None = None,
    scale: float = 100.0,
    animation: bool = True,
    study: Study | None = None,
) -> Path:
    """Write the one-page HTML report of a study, a result or a sweep to ``path``, atomically.

    The page is :func:`report_html`'s (its arguments, and ``path``: the HTML file), written through
    :class:`flexpin.io.OutputSet`.

    The path is checked before the analysis: it must be absent or a regular file (not a directory, a
    link, a device, nor one of the study's input files).

    Returns:
        The path written.

    Raises:
        UsageError: A subject or a section of the wrong kind.
        OutputError: The path is refused or cannot be written; then nothing was written.
    """
    if not isinstance(path, str | os.PathLike):
        raise UsageError(f"report: path must be a file name, got {type(path).__name__}")
    source = subject if isinstance(subject, Study) else study
    inputs = source.files if isinstance(source, Study) else ()
    with OutputSet(inputs) as outputs:
        target = outputs.file(path, "report path")
        text = report_html(
            subject, sections=sections, title=title, scale=scale, animation=animation, study=study
        )
        outputs.stage(target, text)
        outputs.commit()
    assert target is not None
    return target

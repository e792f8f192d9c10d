"""The files of ``flexpin export``: ``arm.inp`` (CalculiX) and ``arm.apdl`` (ANSYS) of one output sample."""

from __future__ import annotations

from flexpin.elastic.whole_arm import ArmStructure
from flexpin.errors import UsageError
from flexpin.export.apdl import apdl_script
from flexpin.export.ccx import ccx_deck
from flexpin.export.model import deck_model

__all__ = ["FORMATS", "deck_files"]

#: Format name -> file name in the output folder.
FORMATS = {"ccx": "arm.inp", "apdl": "arm.apdl"}


def deck_files(
    structure: ArmStructure, sample: int, stride: int, formats: tuple[str, ...], title: str
) -> tuple[dict[str, str], list[str]]:
    """The deck texts of output sample ``sample`` and the notes on what they leave out.

    Args:
        structure: The whole arm (``Result.structure``, at the structure's samples).
        sample: Output sample index (``Result.time_s``), 0 <= sample < number of output samples.
        stride: Structure samples per output sample (``Result.stride``).
        formats: Names among :data:`FORMATS`.
        title: The decks' title line (the study's name).

    Returns:
        (file name -> text, notes).

    Raises:
        UsageError: ``sample`` is out of range or a format is unknown.
        ModelError: The structure cannot be written (joint springs, rigid links, a non-solid section).
    """
    n_out = -(-structure.F.shape[0] // stride)
    if isinstance(sample, bool) or not isinstance(sample, int) or not 0 <= sample < n_out:
        raise UsageError(
            f"--sample must be an integer in [0, {n_out - 1}] (the output samples), got {sample!r}"
        )
    unknown = [f for f in formats if f not in FORMATS]
    if unknown:
        raise UsageError(f"--format must be one of {', '.join(FORMATS)}, got {unknown[0]!r}")
    model = deck_model(structure, sample * stride)
    files: dict[str, str] = {}
    notes: list[str] = []
    for name in formats:
        writer = ccx_deck if name == "ccx" else apdl_script
        text, more = writer(model, title=title)
        files[FORMATS[name]] = text
        notes += [n for n in more if n not in notes]
    return files, notes

"""The whole-arm structure of one sample handed to other FE programs: a CalculiX deck, an ANSYS script.

:func:`deck_model` freezes the structure at a sample, :func:`ccx_deck` and :func:`apdl_script` write
it (``arm.inp``, ``arm.apdl``), :func:`read_dat` reads CalculiX's answer back and
:func:`reference_solution` gives flexpin's own on the same sample, :func:`deck_files` makes the
files of ``flexpin export`` (``docs/export.md``).
"""

from __future__ import annotations

from flexpin.export.apdl import apdl_script
from flexpin.export.ccx import ccx_deck, read_dat
from flexpin.export.files import FORMATS, deck_files
from flexpin.export.model import DeckModel, deck_model, reference_solution

__all__ = [
    "FORMATS",
    "DeckModel",
    "apdl_script",
    "ccx_deck",
    "deck_files",
    "deck_model",
    "read_dat",
    "reference_solution",
]

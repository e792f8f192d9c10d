"""Write ``docs/api.md``: the public names of every flexpin package, from their own docstrings.

Run ``python docs/make_api.py`` after changing a public name or its docstring; ``tests/package``
checks that the page is what this script writes, so the reference cannot drift from the code.
"""

from __future__ import annotations

import importlib
import inspect
import sys
from pathlib import Path

PAGE = Path(__file__).resolve().parent / "api.md"

#: The packages and modules whose ``__all__`` is the public API, in the order of the data flow.
FACES = (
    "flexpin",
    "flexpin.study",
    "flexpin.robot",
    "flexpin.motion",
    "flexpin.fem",
    "flexpin.elastic",
    "flexpin.analysis",
    "flexpin.viz",
    "flexpin.plots",
    "flexpin.sweep",
    "flexpin.resonance_map",
    "flexpin.reports",
    "flexpin.sizing",
    "flexpin.compensation",
    "flexpin.export",
    "flexpin.io",
    "flexpin.errors",
)


def _summary(obj: object) -> str:
    doc = inspect.getdoc(obj) or ""
    return doc.split("\n\n")[0].replace("\n", " ").strip()


def _signature(obj: object) -> str:
    try:
        text = str(inspect.signature(obj))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return ""
    return text if len(text) <= 100 else "(...)"


def page() -> str:
    """The text of ``docs/api.md``."""
    lines = [
        "# API reference",
        "",
        "Generated from the docstrings by `python docs/make_api.py` (do not edit by hand). Each package's",
        "face lists its public names; the first paragraph of each docstring follows. Units are in the names",
        "(`_m`, `_rad`, `_hz`, ...); the docstrings give shapes and equations.",
        "",
    ]
    for face in FACES:
        module = importlib.import_module(face)
        lines += [f"## `{face}`", "", _summary(module), ""]
        for name in sorted(getattr(module, "__all__", ())):
            obj = getattr(module, name)
            if inspect.isclass(obj) or inspect.isfunction(obj):
                kind = "class" if inspect.isclass(obj) else "function"
                lines.append(f"- `{name}{_signature(obj)}` ({kind}): {_summary(obj)}")
            else:
                value = f" = `{obj!r}`" if isinstance(obj, str | int | float) else ""
                lines.append(f"- `{name}`{value}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    PAGE.write_text(page())
    print(f"wrote {PAGE}")
    sys.exit(0)

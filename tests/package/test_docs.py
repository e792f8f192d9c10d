"""The documentation keeps up with the code and the repository stands alone."""

import importlib.util
import inspect
import re

import pytest

from tests.helpers import ROOT


def _make_api():
    spec = importlib.util.spec_from_file_location("make_api", ROOT / "docs" / "make_api.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_api_reference_is_what_the_docstrings_give():
    make_api = _make_api()
    assert (ROOT / "docs" / "api.md").read_text() == make_api.page(), "run: python docs/make_api.py"


@pytest.mark.parametrize("face", _make_api().FACES)
def test_every_public_name_has_a_docstring(face):
    module = importlib.import_module(face)
    assert inspect.getdoc(module), face
    for name in module.__all__:
        obj = getattr(module, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert inspect.getdoc(obj), f"{face}.{name} has no docstring"


#: What no file of the repository may hold: a path outside it, a machine's path, an issue number.
OUTSIDE = re.compile(r"(\.\./sha" + r"red|design" + r"\.md|[Ii]ssue #?\d|/" + "work/|/" + r"root/)")


def test_the_repository_cites_nothing_outside_it():
    skip = {".git", ".venv", "__pycache__", ".pytest_cache", ".ruff_cache", ".mypy_cache", ".hypothesis"}
    found = []
    for path in ROOT.rglob("*"):
        if (
            path.is_file()
            and not skip & set(path.relative_to(ROOT).parts)
            and path.suffix in (".py", ".md", ".toml", ".txt", ".urdf", ".cfg", ".yaml", ".yml", "")
        ):
            text = path.read_text(errors="replace")
            found += [f"{path.relative_to(ROOT)}: {m.group(0)}" for m in OUTSIDE.finditer(text)]
    assert not found, found[:10]

"""The package tree tells the data flow: no import circles, no import that runs back up, no hidden ones.

Each module's flexpin imports are read from its syntax tree (ast). The stages, in order, are the
folders below; a module may import its own stage and the stages before it. Imports inside functions
(or under ``if TYPE_CHECKING``) of flexpin modules are refused: they hide the structure.
"""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src" / "flexpin"

#: The layers, first to last; a module may import only from its own layer and the ones before it.
LAYERS = [
    ["errors"],
    ["base"],
    ["io", "fem", "study"],
    ["robot"],
    ["motion"],
    ["elastic"],
    ["analysis"],
    ["plots", "viz", "sweep", "export", "resonance_map", "compensation"],
    ["seed_study", "reports", "sizing"],
    ["__init__"],
    ["cli"],
    ["__main__"],
]


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(("flexpin", *parts)).removesuffix(".__init__")


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in SRC.rglob("*.py")}


def _imports(path: Path, modules: dict[str, Path]) -> tuple[set[str], list[str]]:
    """The flexpin modules ``path`` imports at module level, and those it imports elsewhere."""
    tree = ast.parse(path.read_text())
    top, hidden = set(), []

    def targets(node: ast.AST) -> list[str]:
        if isinstance(node, ast.Import):
            return [a.name for a in node.names]
        if isinstance(node, ast.ImportFrom) and node.module:
            # "from pkg import sub" imports the module pkg.sub when there is one
            return [
                f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in modules else node.module
                for a in node.names
            ]
        return []

    for node in tree.body:
        for name in targets(node):
            if name.startswith("flexpin"):
                top.add(name)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom) and node not in tree.body:
            hidden += [name for name in targets(node) if name.startswith("flexpin")]
    return top, hidden


def _layer(module: str) -> int:
    first = module.split(".")[1] if "." in module else "__init__"
    for k, names in enumerate(LAYERS):
        if first in names:
            return k
    raise AssertionError(f"{module} is in no layer: add its folder to LAYERS")


def test_every_module_is_in_a_layer():
    for module in _modules():
        _layer(module)


@pytest.mark.parametrize("module", sorted(_modules()))
def test_imports_run_down_the_layers_and_none_is_hidden(module):
    modules = _modules()
    top, hidden = _imports(modules[module], modules)
    assert not hidden, f"{module} imports {hidden} inside a function or a block"
    for name in top:
        assert name in modules, f"{module} imports {name}, which is not a module of flexpin"
        assert _layer(name) <= _layer(module), f"{module} imports {name} from a later stage"


def test_no_import_circle():
    modules = _modules()
    graph = {m: {n for n in _imports(p, modules)[0] if n in modules and n != m} for m, p in modules.items()}
    for m in graph:  # a package imports its own modules for its face; that is not a circle
        graph[m] = {n for n in graph[m] if not n.startswith(m + ".")}
    state: dict[str, int] = {}

    def visit(m: str, trail: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                raise AssertionError("import circle: " + " -> ".join([*trail[trail.index(n) :], n]))
            if n not in state:
                visit(n, [*trail, n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])


def test_the_installed_command_is_the_one_pyproject_declares():
    """An editable install made before the entry point moved keeps the old one: the `flexpin` command
    then imports numpy before its signal handlers are in place (a traceback on an early Ctrl-C)."""
    import tomllib
    from importlib import metadata

    declared = tomllib.loads((SRC.parents[1] / "pyproject.toml").read_text())["project"]["scripts"]["flexpin"]
    try:
        installed = metadata.entry_points(group="console_scripts")["flexpin"].value
    except KeyError:
        pytest.skip("flexpin is not installed (run from a source tree)")
    assert installed == declared, f"reinstall: pip install -e . (installed {installed}, declared {declared})"

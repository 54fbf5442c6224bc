"""The project's layers and its module graph: no module imports a higher layer, and no modules
import each other round a cycle.

Every import counts, at any level of a module (inside functions and ``if TYPE_CHECKING:``
blocks too). ``import a.b`` and ``from a import b`` name the module they load: ``a.b`` where it
is a module of the project, else (``from a import name``) ``a`` itself, its ``a/__init__.py``;
relative imports resolve from the importing module's package. The packages above a module
(``a`` for ``a.b``) run first but are no edge: a package's ``__init__.py`` imports its own
modules, which import each other through it.

The modules are those of regular packages (folders with ``__init__.py``, as setuptools finds
them). A folder below them that is no package is skipped: so a ``robot/runtime/``, the
standalone copy the robot runs (``doe robot export`` writes it into an export folder:
``robot.export.RUNTIME_MODULES`` in their own package folders, importing each other as
``robot.x``, ``sim.x``, ``navdoe.x`` from the copy's root, with no ``runtime/__init__.py``),
would not be taken for modules ``robot.runtime.robot.x``: its modules are the project's own,
checked where they live.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.sparse import csr_array
from scipy.sparse.csgraph import connected_components

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("navdoe", "sim", "nav", "agent", "robot", "doe")  # bottom to top


@dataclass(frozen=True)
class Import:
    """Module ``source`` (file ``path``) imports module ``target`` (a project module or not) at
    ``line``."""

    source: str
    target: str
    path: str
    line: int

    def __str__(self) -> str:
        return f"{self.source} ({self.path}:{self.line}) imports {self.target}"


def project_modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the layers' packages by dotted name (``pkg`` for ``pkg/__init__.py``)."""
    modules = {}
    for top in LAYERS:
        for init in sorted((root / top).rglob("__init__.py")):
            package = init.parent.relative_to(root)
            if not all((root / package.parents[i] / "__init__.py").is_file()
                       for i in range(len(package.parts) - 1)):
                continue  # below a folder that is no package
            for path in sorted(init.parent.glob("*.py")):
                parts = package.parts if path.name == "__init__.py" else (*package.parts, path.stem)
                modules[".".join(parts)] = path
    return modules


def imports_of(name: str, path: str, source: str, modules: set[str]) -> list[Import]:
    """The imports of module ``name`` (file ``path``, text ``source``) in line order, resolved
    against the project's ``modules``."""
    parts = name.split(".") if path.endswith("__init__.py") else name.split(".")[:-1]
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [Import(name, alias.name, path, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # from the package, or node.level - 1 packages above it
                base = ".".join([*parts[:len(parts) - node.level + 1], *filter(None, [base])])
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.append(Import(name, sub if sub in modules else base, path, node.lineno))
    return sorted(dict.fromkeys(found), key=lambda i: i.line)  # once each


def project_imports(root: Path = ROOT) -> list[Import]:
    """Every import between two modules of the project."""
    modules = project_modules(root)
    out = []
    for name, path in modules.items():
        found = imports_of(name, str(path.relative_to(root)), path.read_text(encoding="utf-8"),
                           set(modules))
        out += [i for i in found if i.target.split(".")[0] in LAYERS]
    return out


def layer_violations(imports: list[Import]) -> list[Import]:
    """The imports of a module from a higher layer."""
    def rank(module: str) -> int:
        return LAYERS.index(module.split(".")[0])

    return [i for i in imports if rank(i.target) > rank(i.source)]


def import_cycles(imports: list[Import]) -> list[list[Import]]:
    """The imports within each strongly connected component of more than one module."""
    edges = [i for i in imports if i.source != i.target]
    names = sorted({i.source for i in edges} | {i.target for i in edges})
    index = {n: k for k, n in enumerate(names)}
    rows, cols = [index[i.source] for i in edges], [index[i.target] for i in edges]
    graph = csr_array((np.ones(len(edges)), (rows, cols)), shape=(len(names), len(names)))
    _, label = connected_components(graph, directed=True, connection="strong")
    sizes = np.bincount(label)
    cycles: dict[int, list[Import]] = {}
    for i in edges:
        a, b = label[index[i.source]], label[index[i.target]]
        if a == b and sizes[a] > 1:
            cycles.setdefault(int(a), []).append(i)
    return list(cycles.values())


def test_no_module_imports_a_higher_layer():
    bad = layer_violations(project_imports())
    assert not bad, "imports of a higher layer (" + " < ".join(LAYERS) + "):\n" + "\n".join(
        map(str, bad))


def test_no_import_cycles():
    cycles = import_cycles(project_imports())
    assert not cycles, "\n\n".join(
        "import cycle among " + ", ".join(sorted({i.source for i in cycle})) + ":\n"
        + "\n".join(map(str, cycle)) for cycle in cycles)


def test_imports_resolve_to_submodules_package_names_and_relative_imports():
    modules = {"doe", "doe.design", "doe.design.spec", "doe.run", "doe.run.jobs", "nav"}
    source = """
from doe.design import spec, StudySpec
import doe.run.jobs, nav
from . import spec
from .spec import StudySpec
from .. import run
from ..run.jobs import Job
def later():
    if TYPE_CHECKING:
        from doe import cli
"""
    found = [(i.target, i.line) for i in imports_of("doe.design.plan", "doe/design/plan.py",
                                                     source, modules)]
    assert found == [("doe.design.spec", 2), ("doe.design", 2), ("doe.run.jobs", 3), ("nav", 3),
                     ("doe.design.spec", 4), ("doe.design.spec", 5), ("doe.run", 6),
                     ("doe.run.jobs", 7), ("doe", 10)]
    init = imports_of("doe.design", "doe/design/__init__.py", "from . import spec", modules)
    assert [i.target for i in init] == ["doe.design.spec"]


def test_the_checks_catch_a_higher_layer_and_a_cycle():
    pairs = [("nav.moving", "agent.shield"), ("agent.shield", "nav.moving"), ("doe.a", "doe.b"),
             ("doe.b", "doe.c"), ("doe.c", "doe.a"), ("doe.c", "nav"), ("nav", "nav")]
    imports = [Import(a, b, a.replace(".", "/") + ".py", 1) for a, b in pairs]
    assert layer_violations(imports) == [imports[0]]
    assert sorted(map(len, import_cycles(imports))) == [2, 3]
    assert str(imports[0]) == "nav.moving (nav/moving.py:1) imports agent.shield"

"""The dependency rules of the package, checked on its source with ``ast``.

(a) ``rreo_core`` never imports FreeCAD or Qt; (b) no import circles among the modules of
``rreo_core`` nor among those of ``freecad_workbench`` (imports at module level and inside
functions both count); (c) no module imports or uses (``mod._name``) another module's
``_private`` names; (d) the layers of ``rreo_core``: the ground floor does not import
``formats``, ``cad`` or ``cli``; ``formats`` and ``cad`` do not import ``cli``; ``numerics``
imports nothing else of ``rreo_core``.

Each checker is a plain function of a source tree, so that the tests at the end can run
it on a small synthetic package that breaks its rule and see it fail.
"""

from __future__ import annotations

import ast
import os

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = ("rreo_core", "freecad_workbench")
#: Top-level modules that belong to FreeCAD or Qt (the GUI host), never to the engine.
GUI_MODULES = frozenset(
    {"FreeCAD", "FreeCADGui", "Part", "Sketcher", "pivy", "PySide", "PySide2", "PySide6", "PyQt5", "PyQt6", "qtpy"}
)


# ---------------------------------------------------------------------------------- source model
def find_modules(root, packages=PACKAGES):
    """{dotted module name: (path, is_package)} of every ``.py`` file of the packages."""
    out = {}
    for pkg in packages:
        base = os.path.join(root, pkg)
        for folder, dirs, files in os.walk(base):
            dirs[:] = sorted(d for d in dirs if not d.startswith((".", "__pycache__")))
            rel = os.path.relpath(folder, root).split(os.sep)
            if "__init__.py" not in files:
                continue  # not a package: icons, samples
            for f in sorted(files):
                if not f.endswith(".py"):
                    continue
                if f == "__init__.py":
                    out[".".join(rel)] = (os.path.join(folder, f), True)
                else:
                    out[".".join(rel + [f[:-3]])] = (os.path.join(folder, f), False)
    return out


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _resolve_from(module, is_package, node):
    """The absolute module named by an ``ImportFrom`` node inside ``module``."""
    if node.level == 0:
        return node.module or ""
    parts = module.split(".")
    if not is_package:
        parts = parts[:-1]
    if node.level > 1:
        parts = parts[: len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def _owner(name, modules):
    """The longest prefix of dotted ``name`` that is one of ``modules`` (or None)."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        cand = ".".join(parts[:k])
        if cand in modules:
            return cand
    return None


def scan(root, packages=PACKAGES):
    """Imports and private-name uses of every module.

    Returns
    -------
    modules : dict
        As :func:`find_modules`.
    imports : dict
        {module: [(imported absolute module name, line)]}, every import statement anywhere
        in the module (a ``from X import name`` of a submodule names the submodule).
    private : list of str
        ``"module:line imports/uses other._name"`` for each private name of another module.
    """
    modules = find_modules(root, packages)
    imports, private = {}, []
    for mod, (path, is_pkg) in modules.items():
        with open(path, encoding="utf-8") as fh:
            tree = ast.parse(fh.read(), filename=path)
        found = []
        bound = {}  # local name -> module it is bound to (only modules of the packages)
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    found.append((a.name, node.lineno))
                    if a.asname:
                        bound[a.asname] = a.name
                    else:
                        bound[a.name.split(".")[0]] = a.name.split(".")[0]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve_from(mod, is_pkg, node)
                for a in node.names:
                    full = f"{base}.{a.name}" if base else a.name
                    if full in modules:
                        found.append((full, node.lineno))
                        bound[a.asname or a.name] = full
                        continue
                    found.append((base, node.lineno))
                    owner = _owner(base, modules)
                    if owner is not None and owner != mod and _is_private(a.name):
                        private.append(f"{mod}:{node.lineno} imports {owner}.{a.name}")
        for node in ast.walk(tree):
            if not isinstance(node, ast.Attribute) or not _is_private(node.attr):
                continue
            chain, v = [node.attr], node.value
            while isinstance(v, ast.Attribute):
                chain.append(v.attr)
                v = v.value
            if not isinstance(v, ast.Name) or v.id not in bound:
                continue
            dotted = ".".join([bound[v.id]] + chain[::-1])
            owner = _owner(dotted[: -len(node.attr) - 1], modules)
            if owner is not None and owner != mod and dotted == f"{owner}.{node.attr}":
                private.append(f"{mod}:{node.lineno} uses {owner}.{node.attr}")
        imports[mod] = found
    return modules, imports, sorted(set(private))


def import_graph(modules, imports, package):
    """{module: set of modules} of the imports between modules of one package."""
    inside = {m for m in modules if m == package or m.startswith(package + ".")}
    graph = {m: set() for m in inside}
    for m in inside:
        for name, _ in imports[m]:
            target = _owner(name, inside)
            if target is not None and target != m:
                graph[m].add(target)
    return graph


def cycles(graph):
    """The import circles of a graph: its strongly connected components of more than one
    module, each as a sorted list (Tarjan's algorithm, iterative)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter[0]
        counter[0] += 1
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return sorted(out)


# ---------------------------------------------------------------------------------- the rules
def gui_imports(modules, imports, package="rreo_core"):
    """``"module:line imports X"`` for FreeCAD/Qt imports inside ``package``."""
    return sorted(
        f"{m}:{line} imports {name}"
        for m in modules
        if m == package or m.startswith(package + ".")
        for name, line in imports[m]
        if name.split(".")[0] in GUI_MODULES
    )


#: Modules of ``rreo_core``'s top layer: the command line and the batch engine behind its
#: ``batch`` sub-command, which drive the formats and the CAD path.
FRONT_ENDS = ("cli", "batch")


def _layer(module):
    """ground, formats, cad, numerics or cli (the front ends): the layer of a module of ``rreo_core``."""
    parts = module.split(".")
    if len(parts) > 1 and parts[1] in FRONT_ENDS:
        return "cli"
    return parts[1] if len(parts) > 1 and parts[1] in ("formats", "cad", "numerics") else "ground"


#: Layers of ``rreo_core`` and the layers each may not import.
FORBIDDEN = {
    "ground": ("formats", "cad", "cli"),
    "formats": ("cli",),
    "cad": ("cli",),
    "numerics": ("ground", "formats", "cad", "cli"),
}


def layer_violations(modules, imports, package="rreo_core"):
    """``"module:line imports target"`` for each import against :data:`FORBIDDEN`."""
    inside = {m for m in modules if m == package or m.startswith(package + ".")}
    out = []
    for m in sorted(inside):
        mine = _layer(m)
        for name, line in imports[m]:
            target = _owner(name, inside)
            if target is None or target == m:
                continue
            if _layer(target) in FORBIDDEN.get(mine, ()):
                out.append(f"{m}:{line} imports {target}")
    return sorted(set(out))


@pytest.fixture(scope="module")
def source():
    return scan(REPO)


# ---------------------------------------------------------------------------------- on the package
def test_the_engine_never_imports_freecad_or_qt(source):
    modules, imports, _ = source
    assert "rreo_core.solver" in modules and "freecad_workbench.feature" in modules
    assert gui_imports(modules, imports) == []


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_circles(source, package):
    modules, imports, _ = source
    assert cycles(import_graph(modules, imports, package)) == []


#: Violations left in files other engineers own and are changing now (the solver's
#: engineer: solver, metrics, kernels, fem; blank, initial; the readers).  The strict xfail
#: turns red once they are all gone, so that the mark is removed with them; the subset tests
#: keep new violations out meanwhile.
KNOWN_PRIVATE = []
KNOWN_LAYER = []


def _without_lines(items):
    return {it.split(" ", 1)[0].split(":")[0] + " " + it.split(" ", 1)[1] for it in items}


def test_no_private_names_across_modules(source):
    _, _, private = source
    assert private == []


def test_no_new_private_names_across_modules(source):
    _, _, private = source
    assert _without_lines(private) <= _without_lines(KNOWN_PRIVATE)


def test_layers_of_the_engine(source):
    modules, imports, _ = source
    assert layer_violations(modules, imports) == []


def test_no_new_layer_violations(source):
    modules, imports, _ = source
    assert _without_lines(layer_violations(modules, imports)) <= _without_lines(KNOWN_LAYER)


# ---------------------------------------------------------------------------------- the checkers can fail
def _package(root, files):
    for rel, text in files.items():
        path = os.path.join(root, rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
    return str(root)


def test_checker_finds_a_gui_import_inside_a_function(tmp_path):
    root = _package(tmp_path, {"rreo_core/__init__.py": "", "rreo_core/a.py": "def f():\n    from PySide2 import QtWidgets\n"})
    modules, imports, _ = scan(root, ("rreo_core",))
    assert gui_imports(modules, imports) == ["rreo_core.a:2 imports PySide2"]


def test_checker_finds_a_circle_through_a_function_level_import(tmp_path):
    root = _package(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/a.py": "from . import b\n",
            "pkg/b.py": "def f():\n    from .sub import c\n",
            "pkg/sub/__init__.py": "",
            "pkg/sub/c.py": "from ..a import x\n",
            "pkg/d.py": "import pkg.a\n",  # imports into the circle, is not part of it
        },
    )
    modules, imports, _ = scan(root, ("pkg",))
    assert cycles(import_graph(modules, imports, "pkg")) == [["pkg.a", "pkg.b", "pkg.sub.c"]]


def test_checker_finds_a_package_init_in_a_circle(tmp_path):
    root = _package(tmp_path, {"pkg/__init__.py": "def g():\n    from . import a\n", "pkg/a.py": "from . import helper\n"})
    modules, imports, _ = scan(root, ("pkg",))
    assert cycles(import_graph(modules, imports, "pkg")) == [["pkg", "pkg.a"]]


def test_checker_finds_private_names_imported_or_used(tmp_path):
    root = _package(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/a.py": "_x = 1\n__all__ = []\ndef _f():\n    return _x\n",
            "pkg/b.py": "from .a import _f, __all__\n",
            "pkg/c.py": "from . import a as m\nimport pkg.a\ny = m._x + pkg.a._x + m.__name__.__len__()\n",
        },
    )
    _, _, private = scan(root, ("pkg",))
    assert private == ["pkg.b:1 imports pkg.a._f", "pkg.c:3 uses pkg.a._x"]


def test_checker_finds_layer_violations(tmp_path):
    root = _package(
        tmp_path,
        {
            "rreo_core/__init__.py": "",
            "rreo_core/solver.py": "from .numerics import linalg\n",
            "rreo_core/blank.py": "def f():\n    from .formats import dxf\n",
            "rreo_core/cli.py": "from .cad import meshing\n",
            "rreo_core/formats/__init__.py": "",
            "rreo_core/formats/dxf.py": "from .. import cli\n",
            "rreo_core/cad/__init__.py": "from .meshing import y\n",
            "rreo_core/cad/meshing.py": "from ..solver import x\n",
            "rreo_core/numerics/__init__.py": "",
            "rreo_core/numerics/linalg.py": "from ..errors import E\nfrom . import heap\n",
            "rreo_core/numerics/heap.py": "",
            "rreo_core/errors.py": "",
        },
    )
    modules, imports, _ = scan(root, ("rreo_core",))
    assert layer_violations(modules, imports) == [
        "rreo_core.blank:2 imports rreo_core.formats.dxf",
        "rreo_core.formats.dxf:1 imports rreo_core.cli",
        "rreo_core.numerics.linalg:1 imports rreo_core.errors",
    ]

"""The layers form the DAG model -> controller -> codegen -> sim, imported at module top.

Every import of one vfa package from another must go down the data path (a layer imports
only the layers before it) and stand at module level; command-line modules (``cli.py``) may
load their sub-commands lazily. A violation is reported with file, line and target.

Inside each package the files import each other without a circle: the graph of imports
between the files of one layer (top-level and function-level imports alike, only those under
``if TYPE_CHECKING:`` left out) has no cycle. A circle is reported as the chain of files.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The layers in data-path order: each may import only the ones before it.
LAYERS = ("model", "controller", "codegen", "sim")


def _imports(path: Path, layer: str, root: Path = ROOT):
    """``(line, target layer, inside a function)`` of every import of another layer."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    inner = {id(n) for f in ast.walk(tree) if isinstance(f, ast.FunctionDef | ast.AsyncFunctionDef)
             for n in ast.walk(f) if isinstance(n, ast.Import | ast.ImportFrom)}
    rel = path.relative_to(root / layer).with_suffix("").parts
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: from the module's package, one level up per dot
                pkg = ("vfa", layer, *rel[:-1])
                base = pkg[: len(pkg) - (node.level - 1)]
                names = [".".join(base + ((node.module,) if node.module else ()))]
            else:
                names = [node.module or ""]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "vfa" and len(parts) > 1 and parts[1] in LAYERS and parts[1] != layer:
                yield node.lineno, parts[1], id(node) in inner


def test_layers_form_the_data_path_dag_with_imports_at_module_top():
    wrong_way, late = [], []
    for layer in LAYERS:
        for path in sorted((ROOT / layer).rglob("*.py")):
            for line, target, inside in _imports(path, layer):
                where = f"{path.relative_to(ROOT)}:{line} -> {target}"
                if LAYERS.index(target) > LAYERS.index(layer):
                    wrong_way.append(where)
                if inside and path.name not in ("cli.py", "__main__.py"):
                    late.append(where)
    assert not wrong_way, f"imports against the data path: {wrong_way}"
    assert not late, f"function-level imports between layers: {late}"


def test_the_check_sees_a_violation(tmp_path):
    """The checker is not vacuous: a codegen module importing sim, a late import and a
    relative import that leaves the layer are all reported."""
    fake = tmp_path / "codegen"
    fake.mkdir()
    (fake / "bad.py").write_text("import vfa.sim.loop.plant\nfrom ..sim import x\n\n"
                                 "def f():\n    from vfa.model import y\n")
    found = list(_imports(fake / "bad.py", "codegen", tmp_path))
    assert (1, "sim", False) in found and (5, "model", True) in found
    assert (2, "sim", False) in found


def test_the_import_linter_contract_states_the_same_layers():
    """``make lint`` runs import-linter on the contract in pyproject.toml: the same order."""
    import tomllib

    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (layers,) = [c["layers"] for c in conf["contracts"] if c["type"] == "layers"]
    assert layers == [f"vfa.{name}" for name in reversed(LAYERS)]
    assert sorted(conf["root_packages"]) == sorted(f"vfa.{name}" for name in LAYERS)


def _module_file(parts: tuple[str, ...], layer: str, root: Path) -> Path | None:
    """The file of module ``vfa.<layer>.<...>`` (``x.py`` or ``x/__init__.py``), if any."""
    base = root / layer / Path(*parts[2:]) if len(parts) > 2 else root / layer
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def _same_layer_imports(path: Path, layer: str, root: Path = ROOT) -> Iterator[tuple[Path, int]]:
    """``(imported file, line)`` of every import of a file of the same layer (``from . import
    x`` of a module counts as an import of ``x``, of a name as one of the package)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    typing_only = {id(n) for i in ast.walk(tree)
                   if isinstance(i, ast.If) and "TYPE_CHECKING" in ast.unparse(i.test)
                   for b in i.body for n in ast.walk(b)}
    rel = path.relative_to(root / layer).with_suffix("").parts
    pkg = ("vfa", layer, *rel[:-1])
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            targets = [tuple(a.name.split(".")) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - (node.level - 1)]
                base = base + (tuple(node.module.split(".")) if node.module else ())
            else:
                base = tuple((node.module or "").split("."))
            targets = [base + (a.name,) if _module_file(base + (a.name,), layer, root) else base
                       for a in node.names]
        else:
            continue
        for t in targets:
            if len(t) >= 2 and t[:2] == ("vfa", layer):
                f = _module_file(t, layer, root)
                if f is not None and f != path:
                    yield f, node.lineno


def _import_circles(layer: str, root: Path = ROOT) -> list[str]:
    """Every circle of file imports inside ``layer``: one chain ``a.py:3 -> b.py:7 -> a.py``
    (``x.py:N``: line N of x imports the next file) per strongly connected component of
    more than one file (Tarjan)."""
    graph = {p: dict(_same_layer_imports(p, layer, root))
             for p in sorted((root / layer).rglob("*.py"))}
    index: dict[Path, int] = {}
    low: dict[Path, int] = {}
    stack: list[Path] = []
    comps: list[set[Path]] = []

    def visit(v: Path) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(comp)

    for v in graph:
        if v not in index:
            visit(v)
    circles = []
    for comp in comps:  # one explicit chain through the component, from its first file
        start = min(comp)
        chain, seen = [start], {start}
        while True:
            nxt = next(w for w in graph[chain[-1]] if w in comp and (w == start or w not in seen))
            chain.append(nxt)
            if nxt == start:
                break
            seen.add(nxt)
        circles.append(" -> ".join(f"{a.relative_to(root)}:{graph[a][b]}"
                                   for a, b in zip(chain, chain[1:], strict=False))
                       + f" -> {start.relative_to(root)}")
    return circles


def test_no_import_circle_between_the_files_of_a_package():
    circles = {layer: _import_circles(layer) for layer in LAYERS}
    assert not any(circles.values()), f"file-level import circles: {circles}"


def test_the_circle_check_sees_a_circle(tmp_path):
    """The circle check is not vacuous: a fake package whose ``a`` imports ``b`` at top,
    ``b`` imports ``c`` inside a function and ``c`` imports ``a`` through ``from . import``
    is reported with the whole chain; a ``TYPE_CHECKING`` import and a chain without a
    back edge are not."""
    fake = tmp_path / "sim"
    (fake / "sub").mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    (fake / "sub" / "__init__.py").write_text("")
    (fake / "a.py").write_text("from .sub.b import f\n")
    (fake / "sub" / "b.py").write_text("def f():\n    from vfa.sim.sub import c\n")
    (fake / "sub" / "c.py").write_text("from .. import a\n")
    (fake / "d.py").write_text("from typing import TYPE_CHECKING\n"
                               "if TYPE_CHECKING:\n    from . import e\n")
    (fake / "e.py").write_text("from . import d\nfrom .a import f\n")
    circles = _import_circles("sim", tmp_path)
    assert circles == ["sim/a.py:1 -> sim/sub/b.py:2 -> sim/sub/c.py:1 -> sim/a.py"]

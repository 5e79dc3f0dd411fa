"""The layers form the DAG model -> controller -> codegen -> sim, imported at module top.

Every import of one vfa package from another must go down the data path (a layer imports
only the layers before it) and stand at module level; command-line modules (``cli.py``) may
load their sub-commands lazily. A violation is reported with file, line and target.
"""

from __future__ import annotations

import ast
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
    (fake / "bad.py").write_text("import vfa.sim.plant\nfrom ..sim import x\n\n"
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

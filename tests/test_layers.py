"""The layers, as the README's pipeline draws them: which folder may import which, where
MuJoCo, rerun and matplotlib may be imported, no module reaching into another's
private names, and the size limits (400 lines a module, 80 a function)."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "gaplan_mj"

#: folder -> the gaplan_mj folders/modules it must not import
FORBIDDEN = {
    "grid": {"planner", "nav", "sim", "output", "run", "cli", "benchmark", "sweep"},
    "planner": {"sim", "output", "run", "cli", "benchmark", "sweep"},
    "nav": {"grid", "planner", "sim", "output", "run", "cli", "benchmark", "config", "sweep"},
    "sim": {"planner", "output", "run", "cli", "benchmark", "sweep"},
    "output": {"sim", "planner", "run", "cli", "benchmark", "sweep"},
    "robot": {"grid", "planner", "nav", "sim", "output", "run", "cli", "benchmark", "config", "sweep"},
    "benchmark": {"sim", "output", "run", "cli", "sweep"},
    # the batch layer sits beside the CLI: it calls run, never the single-run command line
    "sweep": {"cli"},
}
#: third-party package -> the only modules that may import it
ONLY_IN = {"mujoco": ("gaplan_mj.sim.",), "rerun": ("gaplan_mj.output.recording",), "matplotlib": ("gaplan_mj.output.plots",)}
#: of the planner, nav may hold the speed profile the planner's time objective uses
ALLOWED = {("planner", "gaplan_mj.nav.profile")}


def modules():
    for p in sorted(SRC.rglob("*.py")):
        parts = list(p.relative_to(SRC.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield p, ".".join(parts), p.name == "__init__.py"


def imports(path: Path, name: str, is_pkg: bool) -> set[str]:
    pkg = name.split(".") if is_pkg else name.split(".")[:-1]
    out = set()
    for n in ast.walk(ast.parse(path.read_text())):
        if isinstance(n, ast.Import):
            out |= {a.name for a in n.names}
        elif isinstance(n, ast.ImportFrom):
            if n.level:
                base = pkg[: len(pkg) - (n.level - 1)]
                mod = ".".join(base + ([n.module] if n.module else []))
                # "from . import x": x may be a module
                out |= {f"{mod}.{a.name}" for a in n.names}
            else:
                mod = n.module
            out.add(mod)
    return out


def test_the_layers_import_one_way():
    bad = []
    for path, name, is_pkg in modules():
        parts = name.split(".")
        folder = parts[1] if len(parts) > 1 else ""
        for imp in imports(path, name, is_pkg):
            top = imp.split(".")[0]
            if top in ONLY_IN and not any(name == m or name.startswith(m) for m in ONLY_IN[top]):
                bad.append(f"{name} imports {imp}")
            if imp.startswith("gaplan_mj.") and folder in FORBIDDEN:
                target = imp.split(".")[1]
                if target in FORBIDDEN[folder] and (folder, imp) not in ALLOWED and not any(
                        imp == a or imp.startswith(a + ".") for f, a in ALLOWED if f == folder):
                    bad.append(f"{name} imports {imp}")
    assert not bad, "\n".join(bad)


def test_the_rule_catches_what_it_should():
    """The checker itself, on a module that breaks every rule."""
    probe = SRC / "nav" / "_probe_layers.py"
    probe.write_text("import mujoco\nfrom ..planner import search\nfrom ..grid.cspace import CSpace\n")
    try:
        found = imports(probe, "gaplan_mj.nav._probe_layers", False)
        assert {"mujoco", "gaplan_mj.planner.search", "gaplan_mj.grid.cspace"} <= found
        with pytest.raises(AssertionError, match="imports mujoco"):
            test_the_layers_import_one_way()
    finally:
        probe.unlink()


def test_no_module_reads_another_modules_private_names():
    bad = []
    for path, name, _ in modules():
        tree = ast.parse(path.read_text())
        own = set()
        for n in ast.walk(tree):
            if isinstance(n, (ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
                own.add(n.name)
            elif isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id in ("self", "cls"):
                own.add(n.attr)
            elif isinstance(n, ast.Name):
                own.add(n.id)
        for n in ast.walk(tree):
            if isinstance(n, ast.ImportFrom) and (n.level or (n.module or "").startswith("gaplan_mj")):
                bad += [f"{name}:{n.lineno} imports {a.name}" for a in n.names if a.name.startswith("_") and not a.name.startswith("__")]
            if isinstance(n, ast.Attribute) and n.attr.startswith("_") and not n.attr.startswith("__"):
                if isinstance(n.value, ast.Name) and n.value.id in ("self", "cls"):
                    continue
                if n.attr not in own:
                    bad.append(f"{name}:{n.lineno} reads {ast.unparse(n)}")
    assert not bad, "\n".join(bad)


def test_modules_and_functions_stay_small():
    big = []
    for path, name, _ in modules():
        text = path.read_text()
        if len(text.splitlines()) > 400:
            big.append(f"{name}: {len(text.splitlines())} lines")
        for n in ast.walk(ast.parse(text)):
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > 80:
                big.append(f"{name}.{n.name}: {n.end_lineno - n.lineno + 1} lines")
    assert not big, "\n".join(big)

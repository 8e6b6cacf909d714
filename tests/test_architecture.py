"""The house's rules (docs/architecture.md): the packages the docs name are the tree's, layers import
only the layers above them (so the contract imports nothing but the contract), folders and modules
stay small, functions short, production gateware has no mutation hooks, the flow's modules import at
module level, and nothing depends on a ../shared folder a user does not have."""

import ast
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
SOURCES = ("qaccel", "gateware", "sw")

#: The layers of docs/architecture.md, lowest first: package prefix -> layer (the longest prefix wins).
#: ``qaccel`` itself stands for its top-level (contract) modules.
LAYERS = {"qaccel": 1, "qaccel.maps": 1, "sw": 2, "gateware": 3, "qaccel.synth": 4, "qaccel.backends": 5, "qaccel.runs": 6,
          "qaccel.layout": 7, "qaccel.board": 7, "qaccel.report": 7, "qaccel.pictures": 7, "qaccel.flow": 8,
          "qaccel.commands": 9, "qaccel.cli": 9}


def _tracked(*paths, suffix=".py"):
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", *paths], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.split()
    return [ROOT / f for f in out if f.endswith(suffix) and (ROOT / f).exists()]


def _module(path):
    name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    return name.removesuffix(".__init__")


def _packages():
    return sorted(_module(p) for p in _tracked(*SOURCES) if p.name == "__init__.py")


def _layer(module):
    best = max((p for p in LAYERS if module == p or module.startswith(p + ".")), key=len, default=None)
    return None if best is None else LAYERS[best]


def test_the_package_table_names_every_package_and_no_other():
    text = DOC.read_text()
    table = set(re.findall(r"^\| `([a-z_.]+)` \|", text, re.M)) & {p for p in re.findall(r"`([a-z_.]+)`", text)}
    named = {p for p in table if p.split(".")[0] in SOURCES}
    assert named == set(_packages())


def test_the_readme_layout_names_every_package():
    layout = (ROOT / "README.md").read_text().split("## Layout", 1)[1].split("\n## ", 1)[0]
    for pkg in _packages():
        assert pkg.replace(".", "/") + "/" in layout, f"README's Layout does not name {pkg}"
    for folder in re.findall(r"^    ([a-z_/]+/)", layout, re.M):
        assert (ROOT / folder).is_dir(), f"README's Layout names {folder}, which does not exist"


def test_layers_import_only_the_layers_above_them():
    wrong = []
    for path in _tracked(*SOURCES):
        mod = _module(path)
        own = 1 if mod.count(".") == 1 and mod.startswith("qaccel.") and mod != "qaccel.cli" else _layer(mod)
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                targets = [node.module]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            for t in targets:
                parts = t.split(".")
                if parts[0] not in SOURCES:
                    continue
                contract = parts[0] == "qaccel" and (len(parts) == 1 or (ROOT / "qaccel" / f"{parts[1]}.py").exists())
                layer = 1 if contract else _layer(t)
                if layer > own:
                    wrong.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {t}")
    assert not wrong, "\n".join(wrong)


@pytest.mark.parametrize("root", SOURCES)
def test_no_folder_holds_more_than_20_modules(root):
    counts = {}
    for path in _tracked(root):
        counts[path.parent] = counts.get(path.parent, 0) + 1
    big = {str(d.relative_to(ROOT)): n for d, n in counts.items() if n > 20}
    assert not big


def test_no_function_is_over_100_lines():
    long = []
    for path in _tracked(*SOURCES, "tests", "bench", "scripts"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > 100:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}: {n} lines")
    assert not long, "\n".join(long)


def test_no_mutation_hook_in_production_gateware():
    found = [f"{p.relative_to(ROOT)}" for p in _tracked("gateware")
             if "formal" not in p.relative_to(ROOT).parts and re.search(r"\bmutation", p.read_text())]
    assert not found


def test_source_modules_are_small():
    """One idea per module: no source file of the three packages over 500 lines."""
    big = [f"{p.relative_to(ROOT)}: {n}" for p in _tracked(*SOURCES) if (n := len(p.read_text().splitlines())) > 500]
    assert not big


def test_no_file_depends_on_a_missing_shared_folder():
    """A user who clones the repo has no ../shared: code and docs cite docs/spec.md instead."""
    for path in _tracked(*SOURCES, "docs", "tests", "bench", "scripts", suffix=""):
        if path.suffix in (".py", ".md") and path != Path(__file__).resolve():
            text = path.read_text()
            assert "SPEC.md" not in text and "../shared" not in text, path


def _imports_in_functions(path):
    found = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if in_function and isinstance(child, (ast.Import, ast.ImportFrom)):
                found.append(child.lineno)
            visit(child, inner)

    visit(ast.parse(path.read_text()), False)
    return found


#: Modules that import inside functions on purpose: the CLI's start-up time (matplotlib, gymnasium,
#: numba and the simulators are loaded only by the commands and pictures that use them).
LAZY = ("qaccel/commands/", "qaccel/pictures/", "sw/plots.py", "sw/gym_ref.py", "qaccel/flow/learn.py")


@pytest.mark.parametrize("path", [p for p in _tracked(*SOURCES)
                                  if not str(p.relative_to(ROOT)).startswith(LAZY)],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_modules_import_at_module_level(path):
    """An import inside a function hides a dependency (or a cycle) from the reader."""
    assert not _imports_in_functions(path)

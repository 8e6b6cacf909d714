"""The module layout the flow relies on: the contract imports nothing from the software half,
the gateware or the flow; the synthesis package stays in small modules; the flow's modules
import at module level."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: The contract shared by sw/, gateware/ and the flow.
CONTRACT = ("tiles", "actions", "prng", "word", "memmap", "maps", "qtable", "runconfig", "record", "errors",
            "thesis", "rewards", "learnconfig", "ecc")
#: Contract modules the contract may import besides those.
CONTRACT_EXTRA = ()


def imports(path):
    """(module imported, level, inside a function?) for every import in ``path``."""
    tree = ast.parse(path.read_text())
    out = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.Import):
                out.extend((a.name, 0, in_function) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level and not child.module:  # from . import x
                    out.extend((a.name, child.level, in_function) for a in child.names)
                else:
                    out.append((child.module, child.level, in_function))
            visit(child, inner)

    visit(tree, False)
    return out


@pytest.mark.parametrize("name", CONTRACT)
def test_contract_imports_only_the_contract(name):
    for module, level, _ in imports(ROOT / "qaccel" / f"{name}.py"):
        top = module.split(".")[0]
        assert top not in ("sw", "gateware"), f"qaccel/{name}.py imports {module}"
        if level or top == "qaccel":
            inner = module.split(".")[1 if top == "qaccel" else 0]
            assert inner in CONTRACT + CONTRACT_EXTRA, f"qaccel/{name}.py imports the flow module {module}"


def test_source_modules_are_small():
    """One idea per module: no source file of the three packages over 500 lines."""
    for pkg in ("qaccel", "gateware", "sw"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            assert len(path.read_text().splitlines()) <= 500, path


FLOW_MODULES = [*sorted((ROOT / "qaccel" / "synth").glob("*.py")),
                *(ROOT / "qaccel" / f"{m}.py" for m in ("flow/run", "report/flow", "flow/sweep",
                                                        "backends/iverilog/inference", "runs/inference",
                                                        "report/metrics", "backends/amaranth/inference",
                                                        "backends/verilog", "runs/learning",
                                                        "backends/amaranth/learner", "backends/iverilog/learner",
                                                        "flow/formal", "backends/base", "backends/registry")),
                ROOT / "qaccel" / "commands" / "synth.py", *sorted((ROOT / "gateware").rglob("*.py"))]
# sw/plots.py and sw/gym_ref.py import matplotlib and gymnasium inside their functions on purpose
# (start-up time of the CLI), not to dodge a cycle; they are not listed.


def test_no_file_depends_on_a_missing_shared_folder():
    """A user who clones the repo has no ../shared: code and docs cite docs/spec.md instead."""
    for pkg in ("qaccel", "gateware", "sw", "docs", "tests", "bench"):
        for path in sorted((ROOT / pkg).rglob("*")):
            if path.suffix in (".py", ".md") and path != Path(__file__).resolve():
                text = path.read_text()
                assert "SPEC.md" not in text and "../shared" not in text, path


@pytest.mark.parametrize("path", FLOW_MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_flow_modules_import_at_module_level(path):
    assert not [m for m, _, in_function in imports(path) if in_function]

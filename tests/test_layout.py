"""The house's import rules (demcore's rooms, each package's docstring): read from the code.

engine < protocol < results < (experiment, yade) < study < cli: a module imports only from its
own room and the rooms below it, and the engine only numpy, numba and demcore.errors. An
import inside a function counts too.
"""
import ast
from pathlib import Path

import pytest

DEMCORE = Path(__file__).resolve().parents[1] / "demcore"
LEVEL = {"errors": 0, "engine": 1, "protocol": 2, "results": 3, "experiment": 4, "yade": 4,
         "study": 5, "cli": 6}


def room(module):
    """The room of a dotted demcore module name ('demcore.engine.state' -> 'engine')."""
    return module.split(".")[1]


def imports(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            yield node.module, node.level
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, 0


MODULES = sorted(p for p in DEMCORE.rglob("*.py") if p.name != "__init__.py" or p.parent != DEMCORE)


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(DEMCORE)) for p in MODULES])
def test_no_module_imports_a_room_above_its_own(path):
    rel = path.relative_to(DEMCORE).with_suffix("")
    own = rel.parts[0]
    for module, level in imports(path):
        assert level == 0, f"{rel}: relative import of {module} (write demcore.ROOM.MODULE)"
        if module.split(".")[0] != "demcore" or module == "demcore":
            continue
        assert LEVEL[room(module)] <= LEVEL[own], f"{rel} imports {module}, a room above it"


def test_the_engine_imports_only_numpy_numba_and_errors():
    allowed = {"numpy", "numba", "math", "dataclasses", "functools", "typing", "hashlib", "os",
               "enum", "collections",
               "pathlib", "__future__"}
    for path in (DEMCORE / "engine").glob("*.py"):
        for module, _ in imports(path):
            top = module.split(".")[0]
            if top == "demcore":
                assert module == "demcore.errors" or room(module) == "engine", (path, module)
            else:
                assert top in allowed, (path.name, module)


def test_every_room_says_what_it_owns_and_may_import():
    for folder in ("engine", "protocol", "results", "study"):
        doc = ast.get_docstring(ast.parse((DEMCORE / folder / "__init__.py").read_text()))
        assert doc and "May import" in doc, folder

"""The type stubs (_forcelab.pyi) name what the native module has, no more and no less, and
every public function and class carries a docstring."""

import ast
import pathlib

import forcelab
from forcelab import _forcelab

STUB = pathlib.Path(forcelab.__file__).with_name("_forcelab.pyi")


def stubbed():
    tree = ast.parse(STUB.read_text())
    names, members = set(), {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            names.add(node.name)
            members[node.name] = {
                n.name for n in node.body if isinstance(n, (ast.FunctionDef, ast.AnnAssign)) and hasattr(n, "name")
            }
            members[node.name] = {m for m in members[node.name] if not m.startswith("_")}
        elif isinstance(node, ast.FunctionDef):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            names.add(node.target.id)
    return names, members


def test_the_stub_names_what_the_module_has():
    names, members = stubbed()
    runtime = {n for n in dir(_forcelab) if not n.startswith("_") or n == "__version__"}
    assert names - {"Floats"} == runtime
    for cls, expected in members.items():
        have = {n for n in dir(getattr(_forcelab, cls)) if not n.startswith("_")}
        if issubclass(getattr(_forcelab, cls), Exception):
            continue
        assert expected == have, cls


def test_everything_public_has_a_docstring():
    for name in forcelab.__all__:
        obj = getattr(forcelab, name)
        if name.startswith("__"):
            continue
        assert obj.__doc__ and obj.__doc__.strip(), name
        for attr in dir(obj) if isinstance(obj, type) and not issubclass(obj, Exception) else []:
            if not attr.startswith("_"):
                assert getattr(obj, attr).__doc__, f"{name}.{attr}"

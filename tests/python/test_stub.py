"""facekeep/_native.pyi names exactly the module's public attributes (classes with their members),
and a module that reports another API level than the add-on's is refused as stale."""
import ast
import pathlib
import types

import facekeep

STUB = pathlib.Path(facekeep.__file__).with_name("_native.pyi")


def stub_names():
    tree = ast.parse(STUB.read_text())
    names = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AnnAssign)):
            names[node.name if isinstance(node, ast.FunctionDef) else node.target.id] = None
        elif isinstance(node, ast.ClassDef):
            members = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and not item.name.startswith("__"):
                    members.add(item.name)
                elif isinstance(item, ast.AnnAssign):
                    members.add(item.target.id)
            names[node.name] = members
    return names


def test_stub_matches_the_module(fk):
    stub = stub_names()
    public = {n for n in dir(fk) if not n.startswith("_")} | {"__version__"}
    assert set(stub) == public
    for name, members in stub.items():
        obj = getattr(fk, name)
        if isinstance(obj, type):
            real = {m for m in vars(obj) if not m.startswith("_")}
            assert members == real, name


def test_stale_module_is_refused(fk, monkeypatch):
    assert facekeep.native_status()[0] is fk and fk.api == facekeep.NATIVE_API
    stale = types.ModuleType("facekeep._native")  # as built from an older source: no api attribute
    monkeypatch.setattr(facekeep, "_native", stale, raising=False)
    monkeypatch.setitem(__import__("sys").modules, "facekeep._native", stale)
    mod, msg = facekeep.native_status()
    assert mod is None and "stale" in msg and "scripts/build.sh" in msg

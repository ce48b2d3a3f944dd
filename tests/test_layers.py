"""The package's layers import only downward, and nothing imports in a circle.

Every import of the package's own modules is read from the source (module level and inside
functions alike: a lazy import is still a dependency), so a new import that runs back up a layer,
or closes a circle, fails here with the modules it ties.
"""

from __future__ import annotations

import ast
import pathlib
import sys

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "python" / "isobridge"

#: The layers, bottom first; a module may import its own layer's modules and any below.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("the model and its records", ("_version", "configfile", "params", "draws", "controllers", "motions", "splits", "suites", "simulate",
                                   "reference", "render")),
    ("the env and the vector env", ("env", "vector")),
    ("controllers by name and model files", ("modelio", "searchpolicy", "policies", "registry", "baselines")),
    ("evaluation and the benchmark, with the Ray executor beside them", ("episodes", "evaluation", "cluster", "benchmark")),
    ("learning: SB3, the search, the zoo, RLlib, Tune", ("wrappers", "sb3", "runs", "search", "training", "zoo", "rllib", "tuning")),
    ("the package's face and the command line", ("__init__", "cli")),
]
LAYER = {m: i for i, (_, mods) in enumerate(LAYERS) for m in mods}


def _imports(path: pathlib.Path) -> set[str]:
    """The package modules ``path`` imports (``_core``, the extension, left out)."""
    modules = {p.stem for p in PACKAGE.glob("*.py")}
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1 and node.module is None:  # from . import x
                out.update(a.name if a.name in modules else "__init__" for a in node.names)
            elif node.level == 1:
                out.add(node.module.split(".")[0])
            elif node.module and node.module.split(".")[0] == "isobridge":
                parts = node.module.split(".")
                out.update([parts[1]] if len(parts) > 1 else (a.name if a.name in modules else "__init__" for a in node.names))
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == "isobridge":
                    out.add(parts[1] if len(parts) > 1 else "__init__")
    out.discard("_core")
    out.discard(path.stem)
    return out


def _graph() -> dict[str, set[str]]:
    return {p.stem: _imports(p) for p in sorted(PACKAGE.glob("*.py"))}


def test_every_module_has_a_layer():
    missing = sorted(set(_graph()) - set(LAYER))
    assert not missing, f"modules on no layer (add them to LAYERS): {missing}"


def test_imports_run_downward_only():
    up = [f"{m} ({LAYERS[LAYER[m]][0]}) imports {d} ({LAYERS[LAYER[d]][0]})"
          for m, deps in _graph().items() for d in sorted(deps) if LAYER[d] > LAYER[m]]
    assert not up, "imports that run back up a layer:\n" + "\n".join(up)


def _circle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` (its modules, the first repeated at the end), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state and (found := visit(d)):
                return found
        stack.pop()
        state[m] = 2
        return None

    for m in graph:
        if m not in state and (circle := visit(m)):
            return circle
    return None


def test_no_import_circle():
    circle = _circle(_graph())
    assert circle is None, "an import circle: " + " -> ".join(circle or [])


def test_the_checks_can_fail(tmp_path, monkeypatch):
    """A lazy import is read, and a circle through it is found."""
    (tmp_path / "a.py").write_text("def f():\n    from .b import g\n")
    (tmp_path / "b.py").write_text("from isobridge.a import f\nimport isobridge._core as _core\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", tmp_path)
    graph = {p.stem: _imports(p) for p in tmp_path.glob("*.py")}
    assert graph == {"a": {"b"}, "b": {"a"}}
    assert _circle(graph) in (["a", "b", "a"], ["b", "a", "b"])


# ---- The Rust crates -------------------------------------------------------------------------------

ROOT = pathlib.Path(__file__).resolve().parents[1]
RUST_CRATES = (ROOT / "env" / "src", ROOT / "python" / "src")
#: The most lines a Rust module may have outside its tests.
MAX_MODULE_LINES = 500


def _without_tests(text: str) -> str:
    """A Rust module's text before its ``#[cfg(test)]`` tests module."""
    i = text.find("#[cfg(test)]\nmod tests")
    return text if i < 0 else text[:i]


def _rust_graph(src: pathlib.Path) -> dict[str, set[str]]:
    """Which modules of a crate each names (``crate::module``, in code or in a doc link), tests left out."""
    import re

    modules = {p.stem for p in src.glob("*.rs")} - {"lib"}
    graph = {}
    for p in sorted(src.glob("*.rs")):
        names = set(re.findall(r"\bcrate::([a-z_][a-z0-9_]*)", _without_tests(p.read_text())))
        graph[p.stem] = (names & modules) - {p.stem}
    return graph


def test_rust_modules_use_each_other_one_way_only():
    for src in RUST_CRATES:
        circle = _circle(_rust_graph(src))
        assert circle is None, f"{src.relative_to(ROOT)}: modules that use each other: " + " -> ".join(circle or [])


def test_rust_modules_are_short():
    long = [f"{p.relative_to(ROOT)}: {n} lines" for src in RUST_CRATES for p in sorted(src.glob("*.rs"))
            if (n := _without_tests(p.read_text()).count("\n")) > MAX_MODULE_LINES]
    assert not long, f"modules over {MAX_MODULE_LINES} lines outside their tests: " + ", ".join(long)

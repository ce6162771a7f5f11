"""The package's shape: no import cycle between its modules (imports inside functions
count too: a lazy import only hides a cycle)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src" / "mesosteel"


def _modules() -> dict[str, Path]:
    mods = {}
    for p in SRC.rglob("*.py"):
        parts = p.relative_to(SRC.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        mods[name] = p
    return mods


def _imports(name: str, path: Path, mods: dict[str, Path]) -> set[str]:
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for a in node.names:
                cand = f"{target}.{a.name}"
                out.add(cand if cand in mods else target)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m in mods and m != name}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle():
    mods = _modules()
    graph = {m: _imports(m, p, mods) for m, p in mods.items()}
    assert _cycles(graph) == []


def test_the_checker_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("area", ["thermo", "pf", "sph", "io", "parallel", "gpu", "couple", "crystal"])
def test_every_area_says_what_it_owns(area):
    doc = ast.get_docstring(ast.parse((SRC / area / "__init__.py").read_text()))
    assert doc and len(doc) > 40


ROOT = SRC.parents[1]
_CITING = [p for d in ("src", "tests", "cases", "benchmarks") for p in (ROOT / d).rglob("*")
           if p.suffix in (".py", ".toml") and "__pycache__" not in p.parts]


#: citations of notes kept outside the repository (the specification's reading guide, and
#: an old folder of design notes); built from parts so that this file does not match itself
_OUTSIDE = r"\b" + "NO" + r"TES\b|docs/" + "parts"


def test_no_source_cites_a_file_outside_the_repository():
    """What the code cites must be in the repository: docs/*.md that exist, and the
    sections of docs/thesis-notes.md that it has."""
    import re

    notes = (ROOT / "docs" / "thesis-notes.md").read_text()
    sections = set(re.findall(r"\*\*(\d+\.\d+) ", notes)) | set(re.findall(r"^## §(\d+) ", notes, re.M))
    bad = []
    for p in _CITING:
        text = p.read_text(errors="replace")
        if re.search(_OUTSIDE, text):
            bad.append(f"{p.relative_to(ROOT)}: cites a note outside the repository")
        for doc in set(re.findall(r"docs/([\w.-]+\.md)", text)):
            if not (ROOT / "docs" / doc).is_file():
                bad.append(f"{p.relative_to(ROOT)}: docs/{doc} does not exist")
        for sec in re.findall(r"thesis-notes\.md §(\d+(?:\.\d+)?)", text):
            if sec not in sections:
                bad.append(f"{p.relative_to(ROOT)}: docs/thesis-notes.md has no §{sec}")
    assert bad == []

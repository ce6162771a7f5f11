"""How much of the CUDA code re-expresses the CPU code: the *twin lines* of ``gpu/``.

A twin line is a code line of a file under ``src/mesosteel/gpu/`` that lies in a run of at
least ``--min`` (default 6) consecutive code lines standing again, in the same order, in a
CPU file of the package (any file outside ``gpu/``). Lines are compared after folding
whitespace; blank lines, comments, docstring lines and imports are skipped (they carry no
physics). Two measures:

- *identical*: the lines are the same text;
- *same shape*: the same after every name, number and string is replaced by a
  placeholder (``x = a * b + 1`` and ``y = c * d + 2`` match) — a hand translation of a CPU
  loop into a CUDA kernel with renamed variables counts here.

Printed per ``gpu/`` file and in total, with the line count of ``gpu/``; ``--rev REV``
measures a committed revision instead of the working tree (``git show``), so that the
figures before and after a change come from one script::

    python benchmarks/twin_lines.py [--rev e6a4f69] [--min 6]
"""
from __future__ import annotations

import argparse
import io
import keyword
import subprocess
import sys
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = "src/mesosteel"


def files(rev: str | None) -> dict[str, str]:
    """path -> text of every .py file of the package, at ``rev`` or in the working tree."""
    if rev is None:
        return {str(p.relative_to(ROOT)): p.read_text() for p in sorted((ROOT / PKG).rglob("*.py"))}
    names = subprocess.run(["git", "ls-tree", "-r", "--name-only", rev, PKG], cwd=ROOT, check=True,
                           capture_output=True, text=True).stdout.split()
    return {n: subprocess.run(["git", "show", f"{rev}:{n}"], cwd=ROOT, check=True, capture_output=True,
                              text=True).stdout for n in names if n.endswith(".py")}


def code_lines(text: str) -> list[tuple[str, str]]:
    """(folded text, shape) of each code line, in order (skipped lines dropped)."""
    skip: set[int] = set()
    shapes: dict[int, list[str]] = {}
    try:
        toks = list(tokenize.generate_tokens(io.StringIO(text).readline))
    except (tokenize.TokenError, SyntaxError):
        toks = []
    prev = None
    for t in toks:
        if t.type == tokenize.STRING and (prev is None or prev.type in (tokenize.NEWLINE, tokenize.NL,
                                                                         tokenize.INDENT, tokenize.DEDENT)):
            skip.update(range(t.start[0], t.end[0] + 1))  # a docstring / bare string statement
        if t.type == tokenize.NAME and not keyword.iskeyword(t.string):
            word = "N"
        elif t.type == tokenize.NUMBER:
            word = "0"
        elif t.type == tokenize.STRING:
            word = "S"
        elif t.type in (tokenize.OP,) or (t.type == tokenize.NAME):
            word = t.string
        else:
            word = None
        if word is not None:
            shapes.setdefault(t.start[0], []).append(word)
        if t.type not in (tokenize.COMMENT, tokenize.NL):
            prev = t
    out = []
    for no, line in enumerate(text.splitlines(), 1):
        s = " ".join(line.split())
        if not s or s.startswith("#") or no in skip or s.startswith(("import ", "from ")):
            continue
        out.append((s, " ".join(shapes.get(no, [s]))))
    return out


def twins(gpu: list[tuple[str, str]], cpu: list[list[tuple[str, str]]], k: int, which: int) -> int:
    """Lines of ``gpu`` covered by a window of ``k`` consecutive lines found in a CPU file."""
    seen = set()
    for lines in cpu:
        keys = [x[which] for x in lines]
        for i in range(len(keys) - k + 1):
            seen.add(tuple(keys[i:i + k]))
    keys = [x[which] for x in gpu]
    covered = [False] * len(keys)
    for i in range(len(keys) - k + 1):
        if tuple(keys[i:i + k]) in seen:
            for m in range(i, i + k):
                covered[m] = True
    return sum(covered)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rev", default=None, help="a git revision (default: the working tree)")
    ap.add_argument("--min", type=int, default=6, help="shortest run that counts [lines]")
    a = ap.parse_args(argv)
    texts = files(a.rev)
    parsed = {p: code_lines(t) for p, t in texts.items()}
    gpu = {p: v for p, v in parsed.items() if "/gpu/" in p}
    cpu = [v for p, v in parsed.items() if "/gpu/" not in p]
    total_lines = sum(len(texts[p].splitlines()) for p in gpu)
    print(f"{a.rev or 'working tree'}: gpu/ {total_lines} lines in {len(gpu)} files; twin lines (runs of "
          f"{a.min}+ code lines also in a CPU file)")
    print(f"  {'file':40s} {'lines':>6s} {'code':>6s} {'identical':>10s} {'same shape':>11s}")
    tot = [0, 0, 0]
    for p, lines in gpu.items():
        ident = twins(lines, cpu, a.min, 0)
        shape = twins(lines, cpu, a.min, 1)
        tot[0] += len(lines)
        tot[1] += ident
        tot[2] += shape
        print(f"  {Path(p).name:40s} {len(texts[p].splitlines()):6d} {len(lines):6d} {ident:10d} {shape:11d}")
    print(f"  {'total':40s} {total_lines:6d} {tot[0]:6d} {tot[1]:10d} {tot[2]:11d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

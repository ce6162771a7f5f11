"""TDB files for multicomponent steels: the steel subset of a large database, its cache, loading.

Owns three things:

* :func:`subset_tdb` — the text of a TDB reduced to a set of elements and phases (the
  commands of the source, unchanged, minus those that name anything else; functions kept
  only when a kept parameter needs them; the comment header — where a database keeps its
  licence — kept verbatim). The subset gives pycalphad exactly the parameters it would pick
  from the whole file for those components and phases, in a fraction of the load time.
* :func:`cache_dir` / :func:`steel_tdb` — the user cache (``$MESOSTEEL_CACHE``, else
  ``~/.cache/mesosteel``) and the steel subset of a database, written there once.
* :func:`load_database` — pycalphad's ``Database`` of a file with one-line errors.

The default steel database is LibreCalphad's "MF Steel" (MIT licence) when the user has it;
the package ships nothing of it, the tests ship a small derived subset with its notice.
"""
from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from ..errors import MesosteelError
from ..io.atomic import atomic_write, atomic_write_text

#: Elements of the steel subset: iron, carbon and the usual alloying additions. Interstitial
#: N, B, H, O and the impurities P, S are left out: the para-equilibrium model has carbon as
#: its only interstitial.
STEEL_ELEMENTS = ("FE", "C", "AL", "CO", "CR", "CU", "MN", "MO", "NB", "NI", "SI", "TI", "V", "W")
#: Phases of the steel subset (cementite is named CEMENTITE_D011 in MF Steel).
STEEL_PHASES = ("BCC_A2", "FCC_A1", "CEMENTITE_D011", "CEMENTITE")

_IDENT = re.compile(r"[A-Z_][A-Z0-9_]*")


class TDBError(MesosteelError):
    """A TDB that cannot be read, or lacks an element or phase that was asked for."""

    exit_code = 2


def cache_dir() -> Path:
    """The user cache of derived thermodynamic data: ``$MESOSTEEL_CACHE`` or ``~/.cache/mesosteel``."""
    root = os.environ.get("MESOSTEEL_CACHE")
    p = Path(root) if root else Path.home() / ".cache" / "mesosteel"
    p.mkdir(parents=True, exist_ok=True)
    return p


def file_digest(path: str | Path) -> str:
    """SHA-256 (first 16 hex digits) of a file's bytes: the key of everything derived from it."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def _commands(text: str):
    """Split TDB text into (header_comment_lines, [command_text, ...]).

    A command runs to its terminating ``!``; lines starting with ``$`` are comments. The
    comment lines before the first command are the header.
    """
    header: list[str] = []
    cmds: list[str] = []
    cur: list[str] = []
    started = False
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("$"):
            if not started:
                header.append(line)
            continue
        if not s:
            continue
        started = True
        while "!" in line:
            head, line = line.split("!", 1)
            cur.append(head + "!")
            cmds.append("\n".join(cur))
            cur = []
            if not line.strip():
                line = ""
                break
        if line.strip():
            cur.append(line)
    return header, cmds


def _words(cmd: str) -> list[str]:
    return cmd.replace("\n", " ").split()


def _constituent_species(array: str) -> list[str]:
    """Species of a parameter's constituent array ``FE,MN:C,VA``."""
    out = []
    for sub in array.split(":"):
        for sp in sub.split(","):
            sp = sp.strip().rstrip("%").upper()
            if sp:
                out.append(sp)
    return out


def subset_tdb(text: str, elements, phases) -> str:
    """TDB text reduced to ``elements`` (plus VA) and those of ``phases`` that it defines.

    Raises :class:`TDBError` if no phase of ``phases`` is in the file.
    """
    keep_el = {e.upper() for e in elements} | {"VA", "/-"}
    want = {p.upper() for p in phases}
    header, cmds = _commands(text)
    functions: dict[str, str] = {}
    kept: list[str] = []
    type_defs: dict[str, str] = {}
    phase_types: set[str] = set()
    params: list[str] = []
    kept_phases: list[str] = []
    for cmd in cmds:
        w = _words(cmd)
        key = w[0].upper()
        if key.startswith("ELEM"):
            if w[1].upper() in keep_el:
                kept.append(cmd)
        elif key.startswith("FUNC"):
            functions[w[1].upper()] = cmd
        elif key.startswith("TYPE_DEF"):
            type_defs.setdefault(w[1], cmd)
        elif key.startswith("DEFINE_SYS") or key.startswith("DEFAULT_COM"):
            kept.append(cmd)
        elif key.startswith("PHASE"):
            name = w[1].upper().split(":")[0]
            if name in want:
                kept_phases.append(name)
                kept.append(cmd)
                phase_types.update(w[2].lstrip("%"))
        elif key.startswith("CONST"):
            name = w[1].upper().split(":")[0]
            if name in want:
                body = cmd.split(":", 1)[1].rsplit("!", 1)[0]
                subs = [t for t in body.split(":")]
                while subs and not subs[-1].strip():
                    subs.pop()
                out_subs = []
                for t in subs:
                    sp = [u.strip() for u in t.replace("\n", " ").split(",") if u.strip()]
                    out_subs.append(",".join(u for u in sp if u.upper().rstrip("%") in keep_el))
                kept.append(f"CONSTITUENT {w[1]} :{' : '.join(out_subs)} : !")
        elif key.startswith("PARA"):
            m = re.match(r"\s*PARA\w*\s+(\w+)\(([^,]+),([^;)]*)", cmd.replace("\n", " "), re.I)
            if not m:
                continue
            if m.group(2).upper() in want and all(s in keep_el for s in _constituent_species(m.group(3))):
                params.append(cmd)
    if not kept_phases:
        raise TDBError(f"the TDB defines none of the phases {', '.join(sorted(want))}")
    # type definitions: those the kept phases use, unless they amend a phase not kept
    tdefs = []
    for code, cmd in type_defs.items():
        if code not in phase_types and code != "%":
            continue
        w = [t.upper() for t in _words(cmd)]
        if "AMEND_PHASE_DESCRIPTION" in w:
            target = w[w.index("AMEND_PHASE_DESCRIPTION") + 1]
            if target != "@" and target not in kept_phases:
                continue
            if "DIS_PART" in w and w[w.index("DIS_PART") + 1] not in kept_phases:
                continue
        tdefs.append(cmd)
    # functions: the transitive closure of the names the kept parameters use
    need: set[str] = set()
    todo = list(params)
    while todo:
        body = todo.pop().upper()
        for ident in _IDENT.findall(body):
            if ident in functions and ident not in need:
                need.add(ident)
                todo.append(functions[ident])
    fn = [functions[k] for k in functions if k in need]  # source order
    elements_cmds = [c for c in kept if _words(c)[0].upper().startswith("ELEM")]
    rest = [c for c in kept if not _words(c)[0].upper().startswith("ELEM")]
    order_sys = [c for c in rest if _words(c)[0].upper().startswith(("DEFINE_SYS", "DEFAULT_COM"))]
    phases_cmds = [c for c in rest if c not in order_sys]
    note = ["$", f"$ Subset of the database above: elements {', '.join(sorted(keep_el - {'/-'}))};",
            f"$ phases {', '.join(kept_phases)}. Commands copied unchanged, others left out.", "$"]
    parts = header + note + elements_cmds + fn + tdefs + order_sys + phases_cmds + params
    return "\n".join(parts) + "\n"


def steel_tdb(source: str | Path, elements=STEEL_ELEMENTS, phases=STEEL_PHASES) -> Path:
    """Path of the steel subset of ``source``, derived once into :func:`cache_dir`."""
    source = Path(source)
    if not source.is_file():
        raise TDBError(f"--tdb {source}: no such file")
    key = hashlib.sha256((file_digest(source) + "|" + ",".join(sorted(elements)) + "|"
                          + ",".join(sorted(phases))).encode()).hexdigest()[:16]
    out = cache_dir() / f"{source.stem}-steel-{key}.tdb"
    if not out.exists():
        try:
            text = source.read_text(encoding="utf-8", errors="replace")
        except OSError as err:
            raise TDBError(f"--tdb {source}: cannot read ({err.strerror})") from None
        sub = subset_tdb(text, elements, phases)
        atomic_write_text(out, sub)
    return out


_DB_CACHE: dict[str, object] = {}


def load_database(path: str | Path):
    """pycalphad ``Database`` of a TDB file (memoised per file content); one-line errors."""
    path = Path(path)
    if not path.is_file():
        raise TDBError(f"--tdb {path}: no such file")
    key = file_digest(path)
    if key in _DB_CACHE:
        return _DB_CACHE[key]
    try:
        from pycalphad import Database
    except ImportError:  # pragma: no cover - pycalphad is a dependency of the thermo extra
        raise TDBError("reading a TDB needs pycalphad: pip install 'mesosteel[thermo]'") from None
    try:
        db = Database(str(path))
    except Exception as err:  # pycalphad raises pyparsing/Value/Key errors of many kinds
        msg = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise TDBError(f"--tdb {path}: pycalphad cannot parse it ({msg[:160]})") from None
    _DB_CACHE[key] = db
    return db


def summary(path: str | Path) -> dict:
    """Elements, atomic masses [g/mol] and phases (with their constituents) of a TDB,
    cached in :func:`cache_dir` so that a steel whose kernels are cached needs no pycalphad."""
    import pickle

    path = Path(path)
    if not path.is_file():
        raise TDBError(f"--tdb {path}: no such file")
    f = cache_dir() / "summaries" / f"{file_digest(path)}.pkl"
    if str(f) in _SUMMARIES:
        return _SUMMARIES[str(f)]
    if f.exists():
        try:
            with open(f, "rb") as fh:
                _SUMMARIES[str(f)] = pickle.load(fh)
                return _SUMMARIES[str(f)]
        except Exception:
            pass
    dbf = load_database(path)
    out = {
        "elements": sorted(e for e in dbf.elements if e not in ("VA", "/-")),
        "masses": {el: float(st.get("mass", 0.0)) for el, st in dbf.refstates.items()},
        "phases": {name: [sorted(str(s.name) for s in sub) for sub in ph.constituents]
                   for name, ph in dbf.phases.items()},
    }
    write_pickle(f, out)
    _SUMMARIES[str(f)] = out
    return out


_SUMMARIES: dict[str, dict] = {}


def write_pickle(path: Path, obj) -> None:
    """A cache entry, written atomically (temporary file, then rename: a reader never sees
    half of it, and two processes filling the cache at once do not clash)."""
    import pickle

    with atomic_write(path) as tmp:
        with open(tmp, "wb") as fh:
            pickle.dump(obj, fh)

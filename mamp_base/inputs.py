"""The one validating loader under every input file: scenario and solution documents (YAML or
JSON), primitive-set and HLUT files (``.npz``: a JSON ``meta`` plus arrays) and results
databases (SQLite).

Whatever a file holds, reading it never raises anything but :class:`UserError` with one
:class:`Problem` per thing wrong (file, place in the document, what, a fix): missing, a
directory, unreadable, not a regular file, empty, too large, not UTF-8, binary, bad syntax,
nested too deeply, YAML aliases that expand beyond reason ("billion laughs"), integers too
long to convert, a format version newer than this reader. The schema checks of each kind of
document live next to its model (scenario.py, solution.py) and report through the same
Problem lines.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mamp_base.errors import Problem, UserError

#: Largest input document read (bytes): 10^5 obstacles take ~5 MB, a long 10-agent solution ~20 MB.
MAX_BYTES = 256 << 20
#: Deepest nesting of lists and mappings accepted (documents nest 6 levels; parsers recurse).
MAX_DEPTH = 100
#: Largest YAML text read by libyaml's (uninterruptible, ~3x faster) loader; JSON is ~50x faster still.
FAST_YAML_BYTES = 1 << 20
#: Most values a YAML document may expand to through aliases (10^5 obstacles are ~7 * 10^5).
MAX_VALUES = 5_000_000


def read_bytes(path: str | Path, what: str, fix: str | None = None, head: int | None = None) -> bytes:
    """The bytes of an input file (only its first ``head`` bytes if given), or UserError saying
    plainly why not."""
    p = Path(path)
    src = str(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise UserError(Problem(src, "", f"{what} file not found", fix)) from None
    except OSError as err:
        raise UserError(Problem(src, "", f"cannot read: {err.strerror or err}", fix)) from None
    if stat.S_ISDIR(st.st_mode):
        raise UserError(Problem(src, "", "is a directory, not a file", f"pass the {what} file inside it"))
    if head is None and stat.S_ISREG(st.st_mode) and st.st_size > MAX_BYTES:
        raise UserError(
            Problem(
                src,
                "",
                f"{st.st_size / 2**20:.0f} MiB is larger than the {MAX_BYTES >> 20} MiB "
                f"an ompl-mamp {what} file may have",
                fix,
            )
        )
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_BYTES + 1 if head is None else head)  # bounded even for /dev/zero or a pipe
    except OSError as err:
        hint = "check its permissions (chmod +r)" if err.errno == 13 else None
        raise UserError(Problem(src, "", f"cannot read: {err.strerror or err}", hint)) from None
    if head is None and len(raw) > MAX_BYTES:
        raise UserError(Problem(src, "", f"more than {MAX_BYTES >> 20} MiB: not an ompl-mamp {what} file", fix))
    if not raw.strip():
        raise UserError(Problem(src, "", "empty file", fix))
    return raw


def read_document(path: str | Path, what: str = "scenario", fix: str | None = None, syntax: str | None = None) -> Any:
    """Parse a YAML or JSON file into plain Python data; ``syntax`` 'json' or 'yaml' (default:
    JSON for a .json suffix, else YAML, which reads JSON too)."""
    src = str(path)
    raw = read_bytes(path, what, fix)
    if b"\x00" in raw:
        raise UserError(Problem(src, "", "binary data, not a YAML or JSON text file", fix))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise UserError(
            Problem(src, f"byte {err.start}", "not UTF-8 text (binary file?)", "save the file as UTF-8")
        ) from None
    if text.startswith("\ufeff"):
        text = text[1:]
    try:
        syntax = syntax or ("json" if Path(path).suffix.lower() == ".json" else "yaml")
        data = _parse_json(text, src) if syntax == "json" else _parse_yaml(text, src)
    except RecursionError:
        raise UserError(Problem(src, "", f"nested more than {MAX_DEPTH} levels deep", fix)) from None
    except ValueError as err:  # e.g. an integer of more than 4300 digits
        what = "an integer with more than 4300 digits" if "digits" in str(err) else f"unreadable value: {err}"
        raise UserError(Problem(src, "", what, "write numbers in floating point, e.g. 1e5")) from None
    depth = nesting_depth(data)
    if depth > MAX_DEPTH:
        raise UserError(Problem(src, "", f"nested {depth} levels deep; ompl-mamp files nest at most {MAX_DEPTH}", fix))
    return data


def _parse_json(text: str, src: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise UserError(Problem(src, f"line {err.lineno} column {err.colno}", f"invalid JSON: {err.msg}")) from None


def _loader(text: str):
    """libyaml's loader for small texts that cannot nest deeper than MAX_DEPTH (its composer
    recurses in C and cannot be interrupted); else the pure-Python one, which polls the run
    budget (mamp_base.budget) at every node and whose recursion ends in a RecursionError."""
    import yaml

    from mamp_base import budget

    fast = getattr(yaml, "CSafeLoader", None)
    small = fast is not None and len(text) <= FAST_YAML_BYTES and depth_bound(text) <= MAX_DEPTH
    base = fast if small else yaml.SafeLoader

    class Loader(base):  # type: ignore[valid-type, misc]
        def compose_node(self, parent, index):
            budget.check()
            return super().compose_node(parent, index)

        def construct_object(self, node, deep=False):
            budget.check()
            return super().construct_object(node, deep)

    return Loader(text)


def _parse_yaml(text: str, src: str) -> Any:
    import yaml

    loader = _loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        n = expanded_size(node, MAX_VALUES)
        if n > MAX_VALUES:
            raise UserError(
                Problem(
                    src,
                    "",
                    f"YAML aliases expand to more than {MAX_VALUES:,} values (an alias bomb?)",
                    "write the values out, without anchors (&) and aliases (*)",
                )
            )
        return loader.construct_document(node)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1} column {mark.column + 1}" if mark is not None else ""
        what = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise UserError(Problem(src, where, f"invalid YAML: {what}")) from None
    finally:
        loader.dispose()


def depth_bound(text: str) -> int:
    """An upper bound of a YAML text's nesting depth: the deepest run of unclosed brackets
    (quotes ignored: over-counting is safe) plus the widest line indent (dashes included)."""
    import numpy as np

    b = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    step = (b == ord("[")).astype(np.int32) + (b == ord("{")) - (b == ord("]")) - (b == ord("}"))
    flow = int(np.cumsum(step).max(initial=0))
    indent = max((len(line) - len(line.lstrip(" -\t")) for line in text.splitlines()), default=0)
    return flow + indent + 2


def expanded_size(node, limit: int) -> int:
    """Values a YAML node graph expands to (aliases counted each time they are used), computed
    over the distinct nodes only, so a billion laughs costs microseconds; stops past ``limit``."""
    sizes: dict[int, int] = {}
    stack = [(node, False)]
    while stack:
        n, done = stack.pop()
        if id(n) in sizes:
            continue
        kids = _children(n)
        if not done and kids:
            stack.append((n, True))
            stack.extend((k, False) for k in kids if id(k) not in sizes)
            continue
        total = 1 + sum(sizes.get(id(k), 1) for k in kids)
        sizes[id(n)] = min(total, limit + 1)
    return sizes[id(node)]


def _children(node) -> list:
    import yaml

    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [x for kv in node.value for x in kv]
    return []


def nesting_depth(data: Any) -> int:
    """Depth of nested lists and mappings (iterative: no recursion on hostile input); stops
    counting past MAX_DEPTH."""
    best = 0
    stack = [(data, 1)]
    seen: set[int] = set()
    while stack:
        v, d = stack.pop()
        if isinstance(v, (list, dict)):
            best = max(best, d)
            if best > MAX_DEPTH or id(v) in seen:
                continue
            seen.add(id(v))
            stack.extend((c, d + 1) for c in (v.values() if isinstance(v, dict) else v))
    return best


# -- format versions --------------------------------------------------------------------
_FORMAT = re.compile(r"([a-z-]+)/(\d+)")


def format_problem(value: Any, expected: str, src: str, what: str, where: str = "format") -> Problem | None:
    """None when ``value`` is ``expected`` (``name/N``); a newer ``name/M`` is refused by name."""
    if value == expected:
        return None
    name, version = _FORMAT.fullmatch(expected).groups()  # type: ignore[union-attr]
    m = _FORMAT.fullmatch(value) if isinstance(value, str) else None
    if value is None:
        return Problem(src, where, f"missing key {where!r}", f"an ompl-mamp {what} file has {where}: {expected}")
    if m and m.group(1) == name and int(m.group(2)) > int(version):
        return Problem(
            src,
            where,
            f"format {value!r} is newer than this ompl-mamp reads ({expected})",
            "upgrade ompl-mamp (pip install -U ompl-mamp), or write the file with this version",
        )
    return Problem(src, where, f"not an ompl-mamp {what} file (format is {value!r}, expected {expected!r})")


# -- .npz files (primitive sets, HLUTs) ---------------------------------------------------
@dataclass(frozen=True)
class Schema:
    """What a ``.npz`` file's JSON ``meta`` and arrays must hold."""

    format: str
    required: dict[str, type]
    optional: dict[str, type] = field(default_factory=dict)
    arrays: dict[str, int] = field(default_factory=dict)  # name -> number of dimensions


#: Bytes of an ``.npz`` array inflated between two polls of the run budget: the 46 MB HLUT took
#: 0.2 s to inflate in one piece, 0.6 s on 2 busy cores, past the deadline of a 5 s run.
NPZ_CHUNK = 4 << 20


def read_npz_array(z, name: str):
    """Array ``name`` of the open ``numpy.lib.npyio.NpzFile`` ``z``, as ``z[name]`` gives it but
    inflated NPZ_CHUNK bytes at a time with the run budget (mamp_base.budget) polled in between, so
    that a deadline or a memory limit stops a big file's load. Formats other than .npy 1.0/2.0 and
    object arrays: ``z[name]``."""
    import numpy as np
    from numpy.lib import format as npf

    from mamp_base import budget

    member = f"{name}.npy"
    if member not in z.zip.namelist():
        return z[name]
    with z.zip.open(member) as f:
        version = npf.read_magic(f)
        header = {(1, 0): npf.read_array_header_1_0, (2, 0): npf.read_array_header_2_0}.get(version)
        if header is None:
            return z[name]
        shape, fortran, dtype = header(f)
        if dtype.hasobject:
            return z[name]  # refused there (allow_pickle=False)
        budget.reserve(dtype.itemsize * math.prod(shape), f"array {name!r}")
        a = np.empty(shape, dtype, order="F" if fortran else "C")
        buf = memoryview(a.ravel(order="K").view(np.uint8))
        for i in range(0, len(buf), NPZ_CHUNK):
            budget.check()
            part = buf[i : i + NPZ_CHUNK]
            while len(part):
                n = f.readinto(part)
                if not n:
                    raise EOFError(f"array {name!r} ends early")
                part = part[n:]
    return a


def load_npz(path: str | Path, what: str, schema: Schema, fix: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """(meta, arrays) of a checked ``.npz`` file; UserError listing every problem of it."""
    import zipfile

    import numpy as np

    src = str(path)
    magic = read_bytes(path, what, fix, head=4)  # missing, directory, unreadable, empty
    if magic != b"PK\x03\x04":
        raise UserError(Problem(src, "", f"not an ompl-mamp {what} file (not a .npz archive)", fix))
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
        if magic == b"PK\x03\x04":  # a zip archive that does not open: damaged, e.g. truncated
            from mamp_base.files import CorruptFile

            raise CorruptFile(Problem(src, "", f"damaged {what} file ({err})", fix)) from None
        raise UserError(Problem(src, "", f"not an ompl-mamp {what} file ({err})", fix)) from None
    problems: list[Problem] = []
    arrays: dict[str, Any] = {}
    with z:
        names = set(z.files)
        if "meta" not in names:
            raise UserError(Problem(src, "meta", f"missing the metadata: not an ompl-mamp {what} file", fix))
        try:
            meta = json.loads(str(z["meta"]))
        except (ValueError, OSError, zipfile.BadZipFile, EOFError) as err:
            raise UserError(Problem(src, "meta", f"damaged metadata ({err})", fix)) from None
        if not isinstance(meta, dict):
            raise UserError(Problem(src, "meta", "expected a JSON object", fix))
        p = format_problem(meta.get("format"), schema.format, src, what)
        if p is not None:
            raise UserError(p)
        for key, kind in {**schema.required, **schema.optional}.items():
            if key not in meta:
                if key in schema.required:
                    problems.append(Problem(src, f"meta.{key}", f"missing key {key!r}", fix))
                continue
            v = meta[key]
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) if kind is float else isinstance(v, kind)
            if not ok or (kind is int and isinstance(v, bool)):
                problems.append(Problem(src, f"meta.{key}", f"expected {kind.__name__}, got {type(v).__name__}", fix))
        for name, ndim in schema.arrays.items():
            if name not in names:
                problems.append(Problem(src, name, f"missing array {name!r}", fix))
                continue
            try:
                a = read_npz_array(z, name)
            except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
                from mamp_base.files import CorruptFile

                raise CorruptFile(Problem(src, name, f"damaged array ({err})", fix)) from None
            if a.ndim != ndim:
                problems.append(Problem(src, name, f"expected a {ndim}-D array, got shape {a.shape}", fix))
            arrays[name] = a
    if problems:
        raise UserError(problems)
    return meta, arrays


# -- results databases --------------------------------------------------------------------
def check_results_db(path: str | Path, tables: dict[str, tuple[str, ...]], must_exist: bool = True) -> None:
    """UserError unless ``path`` is an SQLite database with these tables and columns (a new,
    empty file is fine when not ``must_exist``)."""
    import sqlite3

    src = str(path)
    p = Path(path)
    if not must_exist and (not p.exists() or (p.is_file() and p.stat().st_size == 0)):
        return  # bench creates it
    fix = "pass a database written by `ompl-mamp bench --db FILE`"
    raw = read_bytes(path, "results database", fix, head=16)
    if raw != b"SQLite format 3\x00":
        raise UserError(Problem(src, "", "not an SQLite database", fix))
    try:
        conn = sqlite3.connect(f"file:{p}?mode=ro", uri=True)
        try:
            ok = conn.execute("PRAGMA quick_check").fetchone()
            have = {t: {r[1] for r in conn.execute(f"PRAGMA table_info({t})")} for t in tables}
        finally:
            conn.close()
    except sqlite3.DatabaseError as err:
        raise UserError(Problem(src, "", f"damaged database ({err})", fix)) from None
    problems = [] if ok and ok[0] == "ok" else [Problem(src, "", f"damaged database ({ok and ok[0]})", fix)]
    for t, cols in tables.items():
        if not have[t]:
            problems.append(Problem(src, t, f"missing table {t!r}", fix))
            continue
        missing = [c for c in cols if c not in have[t]]
        if missing:
            problems.append(Problem(src, t, f"missing column(s) {', '.join(missing)}", fix))
    if problems:
        raise UserError(problems)

"""Reading a measured gain matrix for `rovlab analyze --matrix FILE`.

Engineers who measured a steady-state (or single-frequency) gain matrix on a real plant give it
as CSV (comma, semicolon or tab separated; real numbers, or complex cells written ``a+bj`` or
``a+bi`` as Python and MATLAB print them, spaces allowed around the sign) or as JSON
``{"re": [[...]], "im": [[...]]}`` (``im`` optional) in a file whose name ends in ``.json``.
Optional labels: a CSV header row and first column, or JSON ``"outputs"`` and ``"inputs"`` lists.

One rule reads a CSV file, and it never guesses:

* the first row is a **header** when every cell of it is a label (not a number; the corner cell,
  above the label column, may be empty); it is a **data row** when every cell is a number, after
  an optional label in column 1.  A first row that is neither (labels and numbers mixed) is
  refused, naming the cells;
* the rows have a **label column** when the first data row starts with a label; then every data
  row starts with one, and a number there is refused (it is not read as a label);
* a header names one input per value column (plus the corner over a label column): any other
  count is refused, as are ragged rows and a header without data rows.

Cells a reader might take for numbers but rovlab does not read are named as what they look like:
complex numbers in another spelling (``3+j4``, ``4*i``, ``(1,2)`` pairs, polar ``5∠30``), decimal
commas, values separated by spaces, numbers beyond float64.  Files are bounded before they are
parsed (`rovlab._validate.MAX_INPUT_BYTES`, JSON nesting `rovlab._validate.MAX_NESTING`).
Entries beyond 1e150 in magnitude (or nonzero below 1e-150, or spanning more than 200 orders)
are refused here, naming the cell: the scalings square and multiply entries, which overflows
float64 (largest 1.8e308).
"""

from __future__ import annotations

import csv
import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rovlab._validate import load_json, read_input_bytes
from rovlab.errors import InputError

#: the magnitudes the coupling analysis can square and multiply without leaving float64
#: (the same bounds as `rovlab.coupling.analysis.analyze_response`)
MAX_MAGNITUDE = 1e150
MIN_MAGNITUDE = 1e-150
MAX_DECADES = 200


@dataclass(frozen=True)
class GainMatrix:
    """A complex gain matrix with its signal labels and where it came from."""

    G: np.ndarray
    output_labels: tuple[str, ...]
    input_labels: tuple[str, ...]
    source: str


_SIGN_SPACE = re.compile(r"(?<=[0-9.a-zA-Z])\s*([+-])\s*")
_COMPLEX_HINT = ("write complex values as a+bj or a+bi (e.g. 3+4j, 0.5-2i), one per cell")


def _number(text: str) -> complex | None:
    """The number a cell holds in a spelling rovlab reads, or None (labels, typos, other
    spellings: `_not_a_number` says which)."""
    t = text.strip()
    if not t:
        return None
    t = _SIGN_SPACE.sub(r"\1", t)          # "1 + 2i" -> "1+2i"; "1 2" keeps its space
    if re.search(r"\s", t) or "(" in t or ")" in t or "_" in t:
        return None
    if not re.search(r"[0-9]", t) and t.lower().lstrip("+-") not in ("nan", "inf", "infinity"):
        return None                         # a label ("i", "j", "u1" has a digit but no number)
    if t[-1] in "iI":                       # MATLAB's 2i, 1+2i, 1-i
        t = t[:-1] + "j"
    try:
        return complex(t)
    except ValueError:
        return None


def _misspelt(text: str, delimiter: str) -> str | None:
    """What a cell that is not a number rovlab reads looks like, if it looks like a number at all
    (a decimal comma, half of a (re, im) pair, numbers separated by spaces, a complex number in
    another spelling); None for a label."""
    t = text.strip()
    if re.fullmatch(r"[+-]?\d+,\d+(e[+-]?\d+)?", t, re.I):
        return f"{t!r} has a decimal comma; write {t.replace(',', '.')} (a decimal point)"
    if re.fullmatch(r"\(\s*[-+0-9.eE]+\s*|\s*[-+0-9.eE]+\s*\)", t):
        return (f"{t!r} looks like half of a complex pair (re, im) split by the {_name(delimiter)}; "
                + _COMPLEX_HINT)
    if re.fullmatch(r"[-+0-9.eE]+(\s+[-+0-9.eE]+)+", t) and re.search(r"[0-9]\s+[-+]?[0-9.]", t):
        return (f"{t!r} holds numbers separated by spaces; rovlab reads files separated by commas, "
                "semicolons or tabs, one number per cell")
    if re.search(r"[0-9]", t) and re.fullmatch(r"[-+0-9.eEijIJ()*^ ∠<@exp]+", t) and re.search(r"[ijIJ∠<@*^]", t):
        return f"{t!r} looks like a complex number in a spelling rovlab does not read; " + _COMPLEX_HINT
    return None


def _not_a_number(text: str, delimiter: str) -> str:
    """Why a cell is not a number rovlab reads, in words (for the error message)."""
    return _misspelt(text, delimiter) or f"{text.strip()!r} is not a number"


def _is_label(text: str, delimiter: str) -> bool:
    return bool(text) and _number(text) is None and _misspelt(text, delimiter) is None


def _name(delimiter: str) -> str:
    return {",": "comma", ";": "semicolon", "\t": "tab"}.get(delimiter, repr(delimiter))


def _delimiter(lines: list[str]) -> str:
    """Semicolon or tab when every line of the sample has one (spreadsheets that write decimal
    commas separate with them), else comma."""
    sample = [ln for ln in lines[:20] if ln.strip()]
    for d in (";", "\t"):
        if sample and all(d in ln for ln in sample):
            return d
    return ","


def _check(G: np.ndarray, path: str, square: bool, cell=None) -> None:
    """The matrix's size, finiteness, range and connectedness; ``cell(i, j)`` names entry (i, j)
    as the file spells its place (default ``row i+1, column j+1``)."""
    cell = cell or (lambda i, j: f"row {i + 1}, column {j + 1}")
    if G.ndim != 2 or G.size == 0:
        raise InputError(f"{path}: needs a non-empty 2-D matrix")
    if not np.isfinite(G).all():
        r, c = np.argwhere(~np.isfinite(G))[0]
        raise InputError(f"{path}: {cell(r, c)} is not finite (NaN or inf, or beyond float64's 1.8e308)")
    mag = np.abs(G)
    if mag.max() > MAX_MAGNITUDE:
        r, c = np.unravel_index(int(np.argmax(mag)), mag.shape)
        raise InputError(f"{path}: {cell(r, c)} is {G[r, c].real if G[r, c].imag == 0 else G[r, c]:.4g}, beyond the "
                         f"range the analysis can use (magnitudes up to {MAX_MAGNITUDE:g}: the scalings square and "
                         "multiply entries, which overflows float64 beyond 1.8e308); rescale the matrix "
                         "(other units)")
    nz = mag[mag > 0]
    if nz.size and nz.min() < MIN_MAGNITUDE:
        r, c = np.argwhere(mag == nz.min())[0]
        raise InputError(f"{path}: {cell(r, c)} is {mag[r, c]:.4g} in magnitude, below the range the analysis can "
                         f"use ({MIN_MAGNITUDE:g}: its products underflow float64); rescale the matrix or "
                         "write 0 for a negligible entry")
    if nz.size and np.log10(nz.max() / nz.min()) > MAX_DECADES:
        raise InputError(f"{path}: the entries span {nz.min():.3g} .. {nz.max():.3g} in magnitude, more than "
                         f"{MAX_DECADES} orders of magnitude (float64 keeps about 16 digits); rescale rows or "
                         "columns, or write 0 for negligible entries")
    if square and G.shape[0] != G.shape[1]:
        raise InputError(f"{path}: the analysis needs a square matrix, got {G.shape[0]} x {G.shape[1]}")
    for axis, name in ((1, "row"), (0, "column")):
        zero = np.flatnonzero(np.abs(G).sum(axis=axis) == 0)
        if zero.size:
            raise InputError(f"{path}: {name} {zero[0] + 1} is all zero: that {'output' if axis == 1 else 'input'} "
                             "is not connected, so no scaling or pairing exists; remove it")


def read_gain_matrix(path: str | Path, *, square: bool = True) -> GainMatrix:
    """Read a gain matrix from CSV or JSON (a file whose name ends in ``.json`` is JSON; every
    other file is CSV, read by the rule of the module docstring).

    Raises
    ------
    InputError
        Naming the file and, for a bad cell, its row, column and text.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: matrix file does not exist")
    if p.is_dir():
        raise InputError(f"{p}: is a folder, not a matrix file")
    try:
        text = read_input_bytes(p).decode("utf-8-sig")
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None
    except UnicodeDecodeError:
        raise InputError(f"{p}: not a text file (expected CSV or JSON in UTF-8)") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    if p.suffix.lower() == ".json":
        return _read_json(p, text, square)
    return _read_csv(p, text, square)


def _read_json(p: Path, text: str, square: bool) -> GainMatrix:
    try:
        d = load_json(text)
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not valid JSON: {exc}") from None
    if not isinstance(d, dict) or "re" not in d:
        raise InputError(f'{p}: JSON must be an object with "re" (and optionally "im", "outputs", "inputs")')
    unknown = sorted(set(d) - {"re", "im", "outputs", "inputs"})
    if unknown:
        raise InputError(f'{p}: unknown key(s) {unknown}; a matrix file has "re", "im", "outputs", "inputs"')
    rows_re = d["re"]
    rows_im = d.get("im")
    shape = _rect(rows_re, f"{p}: re")
    G = _numeric(rows_re, f"{p}: re").astype(complex)
    if rows_im is not None:
        if _rect(rows_im, f"{p}: im") != shape:
            raise InputError(f"{p}: im has shape {_rect(rows_im, 'im')}, re has {shape}")
        G = G + 1j * _numeric(rows_im, f"{p}: im")
    for key in ("outputs", "inputs"):
        if key in d and (not isinstance(d[key], list) or not all(isinstance(x, str) for x in d[key])):
            raise InputError(f'{p}: "{key}" must be a list of strings')
    outs = tuple(d.get("outputs") or (f"y{i + 1}" for i in range(shape[0])))
    ins = tuple(d.get("inputs") or (f"u{j + 1}" for j in range(shape[1])))
    _check(G, str(p), square, cell=lambda i, j: f"re/im row {i + 1}, column {j + 1}")
    return _labelled(p, G, outs, ins)


def _read_csv(p: Path, text: str, square: bool) -> GainMatrix:
    head = text.lstrip()
    if head[:1] in ("{", "["):
        try:
            load_json(text)
        except (InputError, ValueError):
            pass
        else:
            raise InputError(f"{p}: holds JSON, but its name ends in {p.suffix or '(no suffix)'!r}: rovlab reads "
                             f"a matrix file as JSON only when its name ends in .json; rename it to {p.stem}.json")
    lines = text.splitlines()
    delim = _delimiter(lines)
    rows = []  # (line number, stripped cells)
    for lineno, r in enumerate(csv.reader(lines, delimiter=delim), start=1):
        if any(c.strip() for c in r):
            rows.append((lineno, [c.strip() for c in r]))
    if not rows:
        raise InputError(f"{p}: the file is empty")

    def where(lineno, j):
        return f"{p}: row {lineno}, column {j + 1}"

    def refuse(lineno, j, text_):
        raise InputError(f"{where(lineno, j)}: {_not_a_number(text_, delim)}")

    first_line, first = rows[0]
    is_num = [_number(c) is not None for c in first]
    header = None
    if all(_is_label(c, delim) for c in first[1:]) and (not first[0] or _is_label(first[0], delim)) \
            and (len(first) > 1 or first[0]):
        # every cell a label (the corner over a label column may be empty)
        header, rows = (first_line, first), rows[1:]
        if not rows:
            raise InputError(f"{p}: has a header row ({', '.join(c for c in first if c) or 'empty'}) but no data rows "
                             "below it: the matrix's numbers are missing")
    else:
        # a data row: numbers only, after an optional label in column 1
        body = first[1:] if _is_label(first[0], delim) else first
        off = len(first) - len(body)
        bad = [j + off for j, c in enumerate(body) if _number(c) is None]
        if bad:
            misspelt = [j for j in bad if first[j] and not _is_label(first[j], delim)]
            labels = [j for j in bad if _is_label(first[j], delim)]
            nums = [j for j in range(len(first)) if is_num[j]]
            if misspelt:
                refuse(first_line, misspelt[0], first[misspelt[0]])
            if labels and nums:
                j, k = labels[0], nums[0]
                raise InputError(f"{where(first_line, j)}: {_not_a_number(first[j], delim)}; row {first_line} mixes "
                                 f"labels and numbers (column {j + 1}: {first[j]!r}, column {k + 1}: {first[k]!r}), so "
                                 "it is neither a header (labels only) nor a data row (numbers only, after an "
                                 "optional label in column 1); correct the cell")
            j = bad[0]
            if not first[j]:
                raise InputError(f"{where(first_line, j)}: empty cell")
            refuse(first_line, j, first[j])
    lab_line, lab_row = rows[0]
    labels_col = _is_label(lab_row[0], delim)
    outs_l, data = [], []
    for lineno, r in rows:
        if labels_col:
            if not r[0]:
                raise InputError(f"{where(lineno, 0)}: empty; the rows start with their output's label "
                                 f"(row {lab_line}: {lab_row[0]!r}), so this one needs a label too")
            if not _is_label(r[0], delim):
                raise InputError(f"{where(lineno, 0)}: {r[0]!r} is a number where the rows hold their output's "
                                 f"label (row {lab_line}, column 1: {lab_row[0]!r}); rovlab does not read it as a "
                                 "label: give every row a label, or none")
            outs_l.append(r[0])
        vals = []
        for j, c in enumerate(r[1:] if labels_col else r, start=1 if labels_col else 0):
            if not c:
                raise InputError(f"{where(lineno, j)}: empty cell")
            v = _number(c)
            if v is None:
                refuse(lineno, j, c)
            if not np.isfinite(v) and not re.search(r"inf|nan", c, re.I):
                raise InputError(f"{where(lineno, j)}: {c!r} is beyond float64's range (magnitudes up to 1.8e308); "
                                 "rescale the matrix (other units)")
            vals.append(v)
        data.append((lineno, vals))
    width = len(data[0][1])
    for lineno, vals in data:
        if len(vals) != width:
            raise InputError(f"{p}: ragged matrix: row {lineno} has {len(vals)} values, row {data[0][0]} has {width}")
    G = np.array([vals for _, vals in data], dtype=complex)
    lines_of = [lineno for lineno, _ in data]
    cell = lambda i, j: f"row {lines_of[i]}, column {j + 1 + labels_col}"  # noqa: E731
    _check(G, str(p), square, cell=cell)
    outs = tuple(outs_l) if labels_col else tuple(f"y{i + 1}" for i in range(G.shape[0]))
    if header is not None:
        h_line, h = header
        names = h[1:] if labels_col else h
        if labels_col and len(h) == width:
            names = h  # no corner cell: the header names the value columns only
        if len(names) != width:
            raise InputError(f"{p}: the header (row {h_line}) has {len(names)} input labels "
                             f"({', '.join(map(repr, names))}) for {width} value columns; give one label per column"
                             + (" (and a corner cell, empty or not, over the label column)" if labels_col else ""))
        if not all(names):
            j = names.index("") + (len(h) - len(names))
            raise InputError(f"{where(h_line, j)}: empty header cell; give every value column a label")
        ins = tuple(names)
    else:
        ins = tuple(f"u{j + 1}" for j in range(G.shape[1]))
    return _labelled(p, G, outs, ins)


def _labelled(p: Path, G: np.ndarray, outs, ins) -> GainMatrix:
    if len(outs) != G.shape[0] or len(ins) != G.shape[1]:
        raise InputError(f"{p}: {len(outs)} output and {len(ins)} input labels for a {G.shape[0]} x {G.shape[1]} matrix")
    for kind, labels in (("output", outs), ("input", ins)):
        dup = sorted({x for x in labels if labels.count(x) > 1})
        if dup:
            raise InputError(f"{p}: {kind} labels must be unique; repeated: {dup}")
    return GainMatrix(G, tuple(map(str, outs)), tuple(map(str, ins)), str(p))


def _rect(rows, where) -> tuple[int, int]:
    if not isinstance(rows, list) or not rows or not all(isinstance(r, list) for r in rows):
        raise InputError(f"{where}: must be a list of rows (lists of numbers)")
    widths = {len(r) for r in rows}
    if len(widths) != 1:
        raise InputError(f"{where}: ragged matrix: rows have {sorted(widths)} columns")
    return len(rows), widths.pop()


def _numeric(rows, where) -> np.ndarray:
    for i, r in enumerate(rows):
        for j, v in enumerate(r):
            if isinstance(v, str):
                hint = ("; JSON cells are numbers: give the imaginary parts as \"im\"" if _number(v) is not None
                        else "")
                raise InputError(f"{where}: row {i + 1}, column {j + 1}: {v!r} is not a number{hint}")
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{where}: row {i + 1}, column {j + 1}: {v!r} is not a number")
            if isinstance(v, int) and abs(v) > 1.7e308:
                raise InputError(f"{where}: row {i + 1}, column {j + 1}: {v} is beyond float64's range (1.8e308)")
            if isinstance(v, float) and not np.isfinite(v):
                raise InputError(f"{where}: row {i + 1}, column {j + 1}: beyond float64's range (a number larger "
                                 "than 1.8e308, or inf/NaN)")
    return np.array(rows, dtype=float)

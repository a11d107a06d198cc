"""Argument checkers shared by every design and runtime object.

Each raises `rovlab.errors.InputError` with a message that names the owner (the class or
function the user called), the argument and what it must be, so a wrong value never surfaces as a
numpy traceback from deep inside a computation.
"""

from __future__ import annotations

import math

import numpy as np

from rovlab.errors import InputError


#: the figure formats rovlab writes (``none``: no figure is drawn at all)
FIGURE_FORMATS = ("png", "pdf")


def format_list(text: str, allowed, name: str, extra: str = "") -> tuple:
    """``nc,csv`` -> ("nc", "csv"): at least one, each in ``allowed``, duplicates dropped; the
    InputError names ``name`` (an option or argument) and ends with ``extra``."""
    parts = [p.strip() for p in (text or "").split(",")]
    fmts = tuple(dict.fromkeys(p for p in parts if p))
    if not fmts:
        raise InputError(f"{name}: {text!r} names no format; give one or more of {', '.join(allowed)}, "
                         f"comma-separated{extra}")
    bad = [f for f in fmts if f not in allowed]
    if bad:
        raise InputError(f"{name}: unknown {', '.join(map(repr, bad))}; choose from {', '.join(allowed)}{extra}")
    return fmts


def figure_formats(value, name: str = "figures", allowed=FIGURE_FORMATS) -> tuple:
    """The figure formats of ``--figures`` / ``figures=``: ``"png,pdf"`` (any case) or a sequence
    of names -> ("png", "pdf"); ``"none"`` or an empty sequence -> () (nothing drawn)."""
    if not isinstance(value, str):
        if not value:
            return ()
        value = ",".join(map(str, value))
    text = value.strip().lower()
    if text == "none":
        return ()
    return format_list(text, allowed, name, extra=" (or none)")


def channel_count(owner: str, plant, params: dict) -> int:
    """Number of channels: from ``plant`` (int, python-control system or LinearModel) or from the
    longest per-channel parameter; 1 if everything is scalar."""
    n_plant = None
    if plant is not None:
        if isinstance(plant, (int, np.integer)) and not isinstance(plant, bool):
            n_plant = int(plant)
        elif hasattr(plant, "noutputs"):
            n_plant = int(plant.noutputs)
        elif hasattr(plant, "sys") and hasattr(plant.sys, "noutputs"):
            n_plant = int(plant.sys.noutputs)
        else:
            raise InputError(f"{owner}.design: plant must be None, a channel count or a system "
                             f"with noutputs (got {type(plant).__name__})")
        if n_plant < 1:
            raise InputError(f"{owner}.design: plant gives {n_plant} channels; need at least 1")
    sizes = {}
    for name, value in params.items():
        if value is None or callable(value):
            continue
        a = np.asarray(value)
        if a.ndim == 1 and a.size > 1:
            sizes[name] = a.size
        elif a.ndim == 2:
            sizes[name] = a.shape[0]
    if n_plant is not None:
        n = n_plant
    elif sizes:
        n = max(sizes.values())
    else:
        n = 1
    for name, size in sizes.items():
        if size != n:
            raise InputError(f"{owner}: {name} has {size} entries but the controller has {n} "
                             "channels; give a scalar or one value per channel")
    return n


def per_channel(owner: str, name: str, value, n: int, *, lower: float | None = None,
                 strict: bool = False, allow_inf: bool = False) -> np.ndarray:
    """``value`` (scalar or (n,)) as a float (n,) array, checked against ``lower``."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{owner}: {name} must be a number or one number per channel "
                         f"(got {value!r})") from None
    if a.ndim == 0:
        a = np.full(n, float(a))
    elif a.shape != (n,):
        raise InputError(f"{owner}: {name} must be a scalar or have shape ({n},), got {a.shape}")
    else:
        a = a.copy()
    if np.any(np.isnan(a)) or (not allow_inf and not np.all(np.isfinite(a))):
        raise InputError(f"{owner}: {name} must be finite (got {a})")
    if lower is not None:
        bad = a <= lower if strict else a < lower
        if np.any(bad):
            rel = ">" if strict else ">="
            raise InputError(f"{owner}: {name} must be {rel} {lower:g} on every channel "
                             f"(got {a})")
    return a


def check_dt(owner: str, dt) -> float:
    if dt is None:
        raise InputError(f"{owner}: dt (the sample time, s) is required")
    try:
        h = float(dt)
    except (TypeError, ValueError):
        raise InputError(f"{owner}: dt must be a positive number (got {dt!r})") from None
    if not (math.isfinite(h) and h > 0.0):
        raise InputError(f"{owner}: dt must be a positive finite sample time (got {dt!r})")
    return h


def check_choice(owner: str, name: str, value, choices) -> None:
    if value not in choices:
        raise InputError(f"{owner}: {name} must be one of {choices} (got {value!r})")


def limits(owner: str, umin, umax, n: int) -> tuple[np.ndarray, np.ndarray]:
    lo = per_channel(owner, "umin", -np.inf if umin is None else umin, n, allow_inf=True)
    hi = per_channel(owner, "umax", np.inf if umax is None else umax, n, allow_inf=True)
    if np.any(lo >= hi):
        raise InputError(f"{owner}: umin must be < umax on every channel "
                         f"(got umin={lo}, umax={hi})")
    return lo, hi


def as_vector(owner: str, name: str, value, n: int) -> np.ndarray:
    """A step argument as a float (n,) view; cheap when it already is one."""
    a = np.asarray(value, dtype=float)
    if a.shape != (n,):
        if a.size == n:
            return a.reshape(n)
        raise InputError(f"{owner}.step: {name} must have shape ({n},) for this {n}-channel "
                         f"controller, got {a.shape}; design with plant=<channels> or per-channel "
                         "parameters")
    return a


def positive(name: str, value, *, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r} must be a number") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        need = ">= 0" if allow_zero else "> 0"
        raise InputError(f"{name} = {value!r} must be finite and {need}")
    return v


# ------------------------------------------------------------------------- input files and sizes
# What rovlab reads from a user (vehicle files, scenario files, sweep specs, matrix files) is
# bounded before it is parsed, so that a huge or deeply nested file is refused with a message
# instead of exhausting memory or the interpreter's stack (tomllib and json recurse per level and
# raise RecursionError at about 500 and 1000 levels), and a long computation estimates the memory
# its result needs from its options and refuses early (`check_memory`).

#: the largest input file rovlab reads (bytes); the shipped vehicle files are about 8 kB
MAX_INPUT_BYTES = 16 * 2**20
#: the deepest nesting of arrays and tables an input file may have (a vehicle file needs 4)
MAX_NESTING = 32


def _size_text(n: float) -> str:
    """``n`` bytes in words (binary units: 16 MiB, 1.5 GiB)."""
    n = float(n)
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024.0 or unit == "PiB":
            return f"{n:.0f} bytes" if unit == "bytes" else f"{n:.3g} {unit}"
        n /= 1024.0
    return f"{n:.3g} PiB"  # pragma: no cover


def read_input_bytes(path, *, max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """The content of an input file, at most ``max_bytes`` of it.

    The size is checked before the file is read (a special file such as a FIFO, whose size is
    not known beforehand, is read up to ``max_bytes + 1`` bytes and refused if it has more).

    Raises
    ------
    InputError
        The file is larger than ``max_bytes`` (the message gives both sizes; no path: the caller
        adds it in its own error).
    OSError
        As `open` raises it (missing file, a directory, no permission): the caller words it.
    """
    import os

    size = os.stat(path).st_size
    if size > max_bytes:
        raise InputError(f"the file is {_size_text(size)}, larger than the {_size_text(max_bytes)} rovlab reads "
                         "from an input file; is it the right file?")
    with open(path, "rb") as fh:
        data = fh.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise InputError(f"the file holds more than the {_size_text(max_bytes)} rovlab reads from an input file; "
                         "is it the right file?")
    return data


_TOML_SKIP = None
_JSON_SKIP = None


def _skip_pattern(kind: str):
    """Strings and comments, whose brackets do not nest (compiled once)."""
    import re

    global _TOML_SKIP, _JSON_SKIP
    if kind == "json":
        if _JSON_SKIP is None:
            _JSON_SKIP = re.compile(r'"(?:[^"\\\n]|\\.)*"?')
        return _JSON_SKIP
    if _TOML_SKIP is None:
        _TOML_SKIP = re.compile(r'"""(?:[^\\]|\\.)*?(?:"""|\Z)|\'\'\'.*?(?:\'\'\'|\Z)'
                                r'|"(?:[^"\\\n]|\\.)*"?|\'[^\'\n]*\'?|#[^\n]*', re.S)
    return _TOML_SKIP


def check_nesting(text: str, kind: str = "toml", *, max_depth: int = MAX_NESTING) -> None:
    """Refuse TOML / JSON text whose ``[ ]`` / ``{ }`` nesting exceeds ``max_depth``, before it is
    parsed (the parsers recurse per level; Python's stack gives out at a few hundred).

    Brackets inside strings and TOML comments do not count.  A TOML table header ``[[a]]``
    counts as two levels while it is read, as it is parsed.

    Raises
    ------
    InputError
        Naming the depth and the line where it is first exceeded (no path: the caller adds it).
    """
    if len(text) < 2 * max_depth:
        return
    pat = _skip_pattern(kind)
    # blank out strings and comments, keeping the line breaks so the line number stays right
    stripped = pat.sub(lambda m: "".join(c if c == "\n" else " " for c in m.group()), text)
    # UTF-8 bytes: a multi-byte character never contains an ASCII bracket byte
    raw = stripped.encode("utf-8")
    b = np.frombuffer(raw, dtype=np.uint8)
    step = np.zeros(b.size, dtype=np.int8)
    step[(b == ord("[")) | (b == ord("{"))] = 1
    step[(b == ord("]")) | (b == ord("}"))] = -1
    depth = np.cumsum(step, dtype=np.int32)
    if depth.size and depth.max() > max_depth:
        at = int(np.argmax(depth > max_depth))
        line = raw.count(b"\n", 0, at) + 1
        raise InputError(f"line {line}: nested more than {max_depth} levels deep ([ ] and {{ }}); rovlab reads "
                         f"at most {max_depth} levels of nesting (a vehicle file needs 4)")


def check_depth(data, *, max_depth: int = MAX_NESTING) -> None:
    """Refuse parsed TOML / JSON data nested more than ``max_depth`` levels (dotted TOML keys such
    as ``a.b.c.d = 1`` nest tables without brackets, so `check_nesting` cannot see them).

    Raises
    ------
    InputError
        Naming the key path where the depth is exceeded.
    """
    stack = [(data, 0, "")]
    while stack:
        obj, depth, where = stack.pop()
        if depth > max_depth:
            shown = where if len(where) <= 80 else where[:77] + "..."
            raise InputError(f"{shown or 'the top level'}: nested more than {max_depth} levels deep; rovlab reads at "
                             f"most {max_depth} levels of tables and arrays (a vehicle file needs 4)")
        if isinstance(obj, dict):
            stack.extend((v, depth + 1, f"{where}.{k}" if where else str(k)) for k, v in obj.items())
        elif isinstance(obj, list):
            stack.extend((v, depth + 1, f"{where}[{i}]") for i, v in enumerate(obj))


def load_toml(text: str, *, max_depth: int = MAX_NESTING, max_bytes: int = MAX_INPUT_BYTES) -> dict:
    """`tomllib.loads` with the size, nesting and depth bounds of this module.

    Raises
    ------
    InputError
        Text larger than ``max_bytes`` or nested deeper than ``max_depth``.
    tomllib.TOMLDecodeError
        Not TOML (the caller words it with its file).
    """
    import tomllib

    return _bounded_load(tomllib.loads, text, "toml", max_depth, max_bytes)


def _bounded_load(loads, text: str, kind: str, max_depth: int, max_bytes: int):
    """``loads(text)`` once the text's size and nesting are within the bounds, its result's
    depth checked too (what `load_toml` and `load_json` share)."""
    _check_text_size(text, max_bytes)
    check_nesting(text, kind, max_depth=max_depth)
    try:
        data = loads(text)
    except RecursionError:  # pragma: no cover - check_nesting bounds the depth below the stack's
        raise InputError(f"nested too deeply to parse; rovlab reads at most {max_depth} levels") from None
    check_depth(data, max_depth=max_depth)
    return data


def load_json(text: str, *, max_depth: int = MAX_NESTING, max_bytes: int = MAX_INPUT_BYTES):
    """`json.loads` with the size, nesting and depth bounds of this module.

    Raises
    ------
    InputError
        Text larger than ``max_bytes`` or nested deeper than ``max_depth``.
    json.JSONDecodeError
        Not JSON (the caller words it with its file).
    """
    import json

    return _bounded_load(json.loads, text, "json", max_depth, max_bytes)


def _check_text_size(text: str, max_bytes: int) -> None:
    # a str has at most 4 bytes per character in UTF-8: only long texts need encoding to count
    if len(text) > max_bytes or (4 * len(text) > max_bytes and len(text.encode("utf-8")) > max_bytes):
        raise InputError(f"the text is larger than the {_size_text(max_bytes)} rovlab reads from an input file")


# ------------------------------------------------------------------------------- memory estimates
#: the share of the memory available to this process one computation may plan to use: the rest is
#: for Python, the libraries and whatever else runs on the machine
MEMORY_SHARE = 0.5


def _meminfo_available() -> int | None:
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _cgroup_headroom() -> int | None:
    """What a container's memory limit (cgroup v2, else v1) still allows, or None without one."""
    pairs = (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
             ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes"))
    for limit_file, usage_file in pairs:
        try:
            with open(limit_file, encoding="ascii") as fh:
                raw = fh.read().strip()
            if raw == "max":
                return None
            limit = int(raw)
            with open(usage_file, encoding="ascii") as fh:
                usage = int(fh.read().strip())
        except (OSError, ValueError):
            continue
        if limit >= 2**60:  # cgroup v1 writes "no limit" as a huge number
            return None
        return max(0, limit - usage)
    return None


def _address_space_headroom() -> int | None:
    """What RLIMIT_AS (``ulimit -v``) still allows this process, or None without a limit."""
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, ValueError):  # pragma: no cover - not on POSIX
        return None
    if soft == resource.RLIM_INFINITY:
        return None
    used = 0
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    used = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        pass
    return max(0, soft - used)


def available_memory() -> int | None:
    """Bytes of memory this process can still use, or None if the system does not say.

    The smallest of: ``MemAvailable`` of ``/proc/meminfo`` (else ``os.sysconf`` available
    pages), a container's cgroup memory limit less its usage, and the address-space limit
    (``ulimit -v``) less the process's size.
    """
    import os

    options = [_meminfo_available()]
    if options[0] is None:
        try:
            options[0] = int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            options[0] = None
    options += [_cgroup_headroom(), _address_space_headroom()]
    known = [x for x in options if x is not None]
    return min(known) if known else None


def check_memory(need: int, what: str, fix: str, *, available: int | None = None) -> None:
    """Refuse a computation whose estimated memory ``need`` (bytes) exceeds `MEMORY_SHARE` of what
    the machine has (`available_memory`, or ``available`` when given), before it allocates.

    Parameters
    ----------
    need : int
        The estimate, bytes.
    what : str
        What needs it, with the sizes the estimate comes from ("the simulation: 1e+08 steps x 25
        signals x 8 bytes").
    fix : str
        Which options to change ("shorten the duration or record less often (--record-every)").
    available : int, optional
        Bytes available (default: `available_memory()`; if the system does not say, nothing is
        refused).

    Raises
    ------
    InputError
        ``what`` needs about X, more than the Y this machine can give it; ``fix``.
    """
    avail = available_memory() if available is None else int(available)
    if avail is None:
        return
    budget = MEMORY_SHARE * avail
    if need > budget:
        raise InputError(f"{what} needs about {_size_text(need)} of memory, more than the {_size_text(budget)} "
                         f"rovlab lets one computation plan for ({MEMORY_SHARE:.0%} of the {_size_text(avail)} "
                         f"available); {fix}")

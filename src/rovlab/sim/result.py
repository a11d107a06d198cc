"""The simulation result: named, unit-carrying, immutable time series with provenance.

:func:`rovlab.sim.simulate` returns a :class:`SimResult`.  It holds the common time vector, one
:class:`SignalGroup` per kind of signal (``state``, ``thrust_command``, ``thrust``, ``tau``,
``reference``, ``measurement``, ``tether``, ...) and a provenance record saying what produced it
(rovlab version, vehicle and its hash, seed, controller, scenario, time step).  Everything is
read-only once built.

A result converts to an :class:`xarray.Dataset` (:meth:`SimResult.to_dataset`) or a
:class:`pandas.DataFrame` (:meth:`SimResult.to_dataframe`), and is written as netCDF (the
lossless archive format, read back by :meth:`SimResult.from_netcdf`), CSV or MATLAB ``.mat``.
All files are written atomically (:mod:`rovlab._io`).  Results are never pickled to disk;
``pickle`` support exists only so that Dask can move results between processes, and it rebuilds
the object through the validating constructor.

File formats
------------
netCDF-4 (``to_netcdf``, engine h5netcdf)
    Coordinate ``time`` (s).  One ``float64`` variable per group, named after the group, with
    dimensions ``("time", "<group>_signal")``; the dimension coordinate ``<group>_signal`` holds
    the labels and the coordinate ``<group>_units`` (same dimension) the unit of each signal.
    Each variable's ``units`` attribute is the JSON list of its units (``'["m/s", "m/s"]'``).
    The global attributes are the provenance entries, plus ``rovlab_result_format`` (``1``),
    ``rovlab_groups`` (JSON list of group names, in order) and ``rovlab_events`` (JSON list of
    event strings).
CSV (``to_csv``)
    UTF-8, ``\\n`` line ends.  First a comment block, every line starting with ``#``::

        # rovlab simulation result (rovlab_result_format 1); columns group.label[unit], time in s
        # rovlab_version: 0.1.0
        # seed: 42
        # event[0]: t=3.20 s: thruster T1 saturated

    one ``# key: value`` line per provenance entry (in the provenance's order), then one
    ``# event[i]: text`` line per event.  Then the header row
    ``time,state.u[m/s],state.v[m/s],...,thrust.T1[N],...`` and one row per time step, floats in
    shortest round-trip form.  ``pandas.read_csv(path, comment="#", index_col=0)`` reads it
    (labels and units never contain ``#``, ``,``, ``[`` or ``]``).
MATLAB (``to_mat``, format 5 via :func:`scipy.io.savemat`)
    ``time`` (n_time x 1); per group ``<group>`` (n_time x n_signals double),
    ``<group>_labels`` and ``<group>_units`` (1 x n_signals cell arrays of char);
    ``provenance`` (struct, one field per entry); ``events`` (n_events x 1 cell array).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from rovlab.errors import RovlabError
from rovlab._io import atomic_write

__all__ = ["SignalGroup", "SimResult", "RESULT_FORMAT"]

#: Version of the on-disk layout described in the module docstring.
RESULT_FORMAT = 1

_GROUP_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,47}$")
_PROVENANCE_KEY = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")
# Characters that would break "group.label[unit]" CSV headers, CSV comments or lookups.
_FORBIDDEN_IN_LABEL = set(".,[]#\"'") | {" ", "\t", "\n", "\r"}
_FORBIDDEN_IN_UNIT = set(",[]#\"") | {"\t", "\n", "\r"}
_RESERVED_GROUPS = {"time", "provenance", "events"}
_RESERVED_GROUP_SUFFIXES = ("_signal", "_units", "_labels")
_RESERVED_ATTRS = {"rovlab_result_format", "rovlab_groups", "rovlab_events"}
_INT64 = np.iinfo(np.int64)
_FORMATS = {"nc": "to_netcdf", "csv": "to_csv", "mat": "to_mat"}


def _readonly_float_array(values: Any, what: str, ndim: int) -> np.ndarray:
    """Copy ``values`` into a new read-only float64 array of dimension ``ndim``."""
    try:
        arr = np.array(values, dtype=np.float64, copy=True, order="C")
    except (TypeError, ValueError) as exc:
        raise RovlabError(f"{what}: cannot convert to float64 ({exc})") from None
    if arr.ndim != ndim:
        shape = "(n_time,)" if ndim == 1 else "(n_time, n_signals)"
        raise RovlabError(f"{what}: expected a {ndim}-D array {shape}, got shape {arr.shape}")
    arr.flags.writeable = False
    return arr


def _str_tuple(seq: Any, what: str) -> tuple[str, ...]:
    if isinstance(seq, (str, bytes)):
        raise RovlabError(
            f"{what} must be a sequence of strings, one per column, not the single string "
            f"{seq!r}"
        )
    try:
        items = tuple(seq)
    except TypeError:
        raise RovlabError(f"{what} must be a sequence of strings, got {type(seq).__name__}")
    bad = [s for s in items if not isinstance(s, str)]
    if bad:
        raise RovlabError(f"{what} must all be str; got {bad[0]!r} ({type(bad[0]).__name__})")
    return items


@dataclass(frozen=True, eq=False, repr=False)
class SignalGroup:
    """One kind of signal of a simulation, sampled on the result's time vector.

    Parameters
    ----------
    name : str
        Group name, a MATLAB/netCDF-safe identifier: ``state``, ``thrust_command``, ``thrust``,
        ``tau``, ``reference``, ``measurement``, ``tether``, ...  (letter first, then letters,
        digits, ``_``; at most 48 characters; not ``time``, ``provenance`` or ``events``; not
        ending in ``_signal``, ``_units`` or ``_labels``).
    values : array_like, shape (n_time, n_signals)
        Samples, one column per signal.  Copied into a new read-only ``float64`` array; all
        values must be finite.
    labels : sequence of str
        Canonical signal names, one per column, unique within the group: ``u v w p q r x y z phi
        theta psi`` for the state (MSS order), ``X Y Z K M N`` for generalized forces,
        ``T1..Tn`` for thrusters.  No whitespace and none of ``. , [ ] # " '``.
    units : sequence of str
        SI unit of each column (``"m/s"``, ``"rad/s"``, ``"m"``, ``"rad"``, ``"N"``,
        ``"N m"``; ``""`` for dimensionless).  None of ``, [ ] # "``.

    Raises
    ------
    RovlabError
        The message names the group and what is wrong (shape, label count, duplicate label,
        non-finite value with its row and column).

    Notes
    -----
    Equality (``==``) compares name, labels, units and the exact values; groups are not
    hashable.
    """

    name: str
    values: np.ndarray
    labels: tuple[str, ...]
    units: tuple[str, ...]

    def __post_init__(self) -> None:
        name = self.name
        if not isinstance(name, str) or not _GROUP_NAME.match(name):
            raise RovlabError(
                f"signal group name {name!r} is not allowed: use a letter followed by letters, "
                "digits or '_' (at most 48 characters), e.g. 'state' or 'thrust_command'"
            )
        if name in _RESERVED_GROUPS or name.endswith(_RESERVED_GROUP_SUFFIXES):
            raise RovlabError(
                f"signal group name {name!r} is reserved (names 'time', 'provenance', 'events' "
                "and suffixes '_signal', '_units', '_labels' are used in the saved files)"
            )
        where = f"signal group {name!r}"
        values = _readonly_float_array(self.values, f"{where}: values", ndim=2)
        labels = _str_tuple(self.labels, f"{where}: labels")
        units = _str_tuple(self.units, f"{where}: units")
        n_cols = values.shape[1]
        if n_cols == 0:
            raise RovlabError(f"{where}: has no signals (0 columns); leave the group out instead")
        if len(labels) != n_cols:
            raise RovlabError(
                f"{where}: values have {n_cols} columns but {len(labels)} labels were given "
                f"({', '.join(labels) or 'none'})"
            )
        if len(units) != n_cols:
            raise RovlabError(
                f"{where}: values have {n_cols} columns but {len(units)} units were given"
            )
        seen: set[str] = set()
        for lab in labels:
            if not lab or set(lab) & _FORBIDDEN_IN_LABEL:
                raise RovlabError(
                    f"{where}: label {lab!r} is not allowed; labels must be non-empty and "
                    "contain no whitespace and none of . , [ ] # \" '"
                )
            if lab in seen:
                raise RovlabError(f"{where}: label {lab!r} appears more than once")
            seen.add(lab)
        for lab, unit in zip(labels, units):
            if set(unit) & _FORBIDDEN_IN_UNIT:
                raise RovlabError(
                    f"{where}: unit {unit!r} of {lab!r} is not allowed; units must contain "
                    "none of , [ ] # \" and no tabs or line breaks"
                )
        bad = ~np.isfinite(values)
        if bad.any():
            row, col = (int(i) for i in np.argwhere(bad)[0])
            raise RovlabError(
                f"{where}: {int(bad.sum())} non-finite value(s), first at row {row} in column "
                f"{labels[col]!r} ({values[row, col]!r}); a result holds finite numbers only — "
                "a diverging simulation should raise SimulationDiverged instead"
            )
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "units", units)

    @property
    def n_signals(self) -> int:
        """Number of signals (columns)."""
        return self.values.shape[1]

    def index(self, label: str) -> int:
        """Column index of ``label``.

        Parameters
        ----------
        label : str
            A label of this group.

        Returns
        -------
        int

        Raises
        ------
        RovlabError
            ``label`` is not in the group; the message lists the labels.
        """
        try:
            return self.labels.index(label)
        except ValueError:
            raise RovlabError(
                f"signal group {self.name!r} has no signal {label!r}; it has "
                f"{', '.join(self.labels)}"
            ) from None

    def column(self, label: str) -> np.ndarray:
        """Read-only 1-D view of the samples of ``label`` (length n_time)."""
        return self.values[:, self.index(label)]

    def unit(self, label: str) -> str:
        """Unit of ``label``."""
        return self.units[self.index(label)]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SignalGroup):
            return NotImplemented
        return (
            self.name == other.name
            and self.labels == other.labels
            and self.units == other.units
            and self.values.shape == other.values.shape
            and bool(np.array_equal(self.values, other.values))
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"SignalGroup(name={self.name!r}, n_time={self.values.shape[0]}, "
            f"labels={self.labels!r}, units={self.units!r})"
        )

    def __reduce__(self):  # transport (Dask), not storage; goes through validation again
        return (type(self), (self.name, self.values, self.labels, self.units))


def _check_provenance(prov: Any) -> dict[str, str | int | float]:
    if not isinstance(prov, Mapping):
        raise RovlabError(f"provenance must be a mapping, got {type(prov).__name__}")
    out: dict[str, str | int | float] = {}
    for key, value in prov.items():
        if not isinstance(key, str) or not _PROVENANCE_KEY.match(key):
            raise RovlabError(
                f"provenance key {key!r} is not allowed: use a letter followed by letters, "
                "digits or '_' (at most 63 characters), e.g. 'vehicle_sha256'"
            )
        if key in _RESERVED_ATTRS:
            raise RovlabError(f"provenance key {key!r} is reserved for the file format")
        if isinstance(value, np.generic) and not isinstance(value, np.bool_):
            value = value.item()
        if isinstance(value, (bool, np.bool_)):
            raise RovlabError(
                f"provenance {key!r} = {value!r}: booleans have no netCDF attribute type; "
                "store 0/1 or a string"
            )
        if isinstance(value, str):
            if "\n" in value or "\r" in value:
                raise RovlabError(
                    f"provenance {key!r}: line breaks are not allowed (the CSV header keeps one "
                    "entry per line)"
                )
        elif isinstance(value, int):
            if not _INT64.min <= value <= _INT64.max:
                raise RovlabError(
                    f"provenance {key!r} = {value}: does not fit in a 64-bit integer "
                    "(netCDF attributes); store it as a string, e.g. str(seed)"
                )
        elif isinstance(value, float):
            if not math.isfinite(value):
                raise RovlabError(f"provenance {key!r} = {value!r}: must be finite")
        else:
            raise RovlabError(
                f"provenance {key!r}: values must be str, int or float, got "
                f"{type(value).__name__}"
            )
        out[key] = value
    return out


@dataclass(frozen=True, eq=False, repr=False)
class SimResult:
    """The immutable outcome of one closed-loop simulation.

    Parameters
    ----------
    time : array_like, shape (n_time,)
        Sample instants in s, strictly increasing and finite (at least one sample).  Copied
        into a read-only ``float64`` array.  A simulation recorded every k-th integration step
        (``record_every``) has samples k steps apart, and its last interval may be shorter (the
        final step is always recorded).
    groups : mapping of str to SignalGroup, or iterable of SignalGroup
        The signal groups, each with ``n_time`` rows; a mapping's keys must equal the groups'
        names.  Stored, in the given order, as a read-only :class:`types.MappingProxyType`.
    provenance : mapping of str to str, int or float, optional
        What produced the result, e.g. ``rovlab_version``, ``vehicle_name``, ``vehicle_sha256``,
        ``seed``, ``controller``, ``scenario``, ``dt``, ``created_by``.  Keys are identifiers
        (they become netCDF attributes and MATLAB struct fields); values must be netCDF
        compatible: str (no line breaks), int (64-bit) or finite float.  bool is refused (store
        0/1).  Stored as a read-only mapping.
    events : sequence of str, optional
        Notable events in time order, e.g. ``"t=3.20 s: thruster T1 saturated"``.

    Raises
    ------
    RovlabError
        A group's row count differs from ``len(time)``, time is not strictly increasing or not
        finite, or any :class:`SignalGroup` or provenance check fails.  The message names the
        group or key and the problem.

    Notes
    -----
    Signals are looked up by label with :meth:`signal` or ``result["u"]``; a label that occurs
    in several groups is written ``"group.label"`` (``result["reference.x"]``).  Equality
    (``==``) compares everything exactly; results are not hashable.  Pickling works (for Dask
    transport) and re-validates on load; use :meth:`to_netcdf` / :meth:`save` for storage.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(3) * 0.1
    >>> state = SignalGroup("state", np.zeros((3, 2)), ("u", "x"), ("m/s", "m"))
    >>> res = SimResult(t, {"state": state}, {"seed": 1})
    >>> res["x"].shape
    (3,)
    """

    time: np.ndarray
    groups: Mapping[str, SignalGroup]
    provenance: Mapping[str, str | int | float] = field(default_factory=dict)
    events: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        time = _readonly_float_array(self.time, "time", ndim=1)
        if time.size == 0:
            raise RovlabError("time: a result needs at least one sample")
        if not np.all(np.isfinite(time)):
            i = int(np.flatnonzero(~np.isfinite(time))[0])
            raise RovlabError(f"time: time[{i}] = {time[i]!r} is not finite")
        steps = np.diff(time)
        if np.any(steps <= 0):
            i = int(np.flatnonzero(steps <= 0)[0])
            raise RovlabError(
                f"time must be strictly increasing; time[{i + 1}] = {time[i + 1]!r} s does not "
                f"exceed time[{i}] = {time[i]!r} s"
            )

        raw = self.groups
        if isinstance(raw, Mapping):
            items = list(raw.items())
        elif isinstance(raw, SignalGroup):
            items = [(raw.name, raw)]
        else:
            try:
                items = [(getattr(g, "name", None), g) for g in raw]
            except TypeError:
                raise RovlabError(
                    "groups must be a mapping name -> SignalGroup or an iterable of SignalGroup"
                ) from None
        groups: dict[str, SignalGroup] = {}
        for key, group in items:
            if not isinstance(group, SignalGroup):
                raise RovlabError(
                    f"groups[{key!r}] is a {type(group).__name__}, not a SignalGroup"
                )
            if key != group.name:
                raise RovlabError(
                    f"groups: key {key!r} does not match the group's name {group.name!r}"
                )
            if key in groups:
                raise RovlabError(f"groups: signal group {key!r} appears more than once")
            n_rows = group.values.shape[0]
            if n_rows != time.size:
                raise RovlabError(
                    f"signal group {key!r}: has {n_rows} rows but time has {time.size} samples"
                )
            groups[key] = group

        provenance = _check_provenance(self.provenance)
        events = _str_tuple(self.events, "events")
        for i, e in enumerate(events):
            if "\n" in e or "\r" in e:
                raise RovlabError(
                    f"events[{i}]: line breaks are not allowed (one event per line in the CSV "
                    f"header): {e!r}"
                )

        object.__setattr__(self, "time", time)
        object.__setattr__(self, "groups", MappingProxyType(groups))
        object.__setattr__(self, "provenance", MappingProxyType(provenance))
        object.__setattr__(self, "events", events)

    # ------------------------------------------------------------------ lookup

    @property
    def n_time(self) -> int:
        """Number of time samples."""
        return self.time.size

    @property
    def record_every(self) -> int:
        """Integration steps per recorded sample (``simulate(..., record_every=k)``; provenance
        ``record_every``; 1 when the result does not say, as before the option existed)."""
        return int(self.provenance.get("record_every", 1))

    @property
    def record_interval(self) -> float:
        """Seconds between recorded samples (the last interval may be shorter: the final step is
        always recorded); from the provenance, else the first time step."""
        if "record_interval" in self.provenance:
            return float(self.provenance["record_interval"])
        return float(self.time[1] - self.time[0]) if self.time.size > 1 else 0.0

    @property
    def signal_names(self) -> tuple[str, ...]:
        """All signals as ``"group.label"``, in group and column order."""
        return tuple(f"{g.name}.{lab}" for g in self.groups.values() for lab in g.labels)

    def _locate(self, label: str) -> tuple[SignalGroup, int]:
        if not isinstance(label, str):
            raise TypeError(f"signal names are str, got {type(label).__name__}")
        if "." in label:
            gname, _, lab = label.partition(".")
            group = self.groups.get(gname)
            if group is None:
                raise RovlabError(
                    f"no signal group {gname!r} (in {label!r}); groups are "
                    f"{', '.join(self.groups) or 'none'}"
                )
            return group, group.index(lab)
        hits = [(g, g.labels.index(label)) for g in self.groups.values() if label in g.labels]
        if len(hits) == 1:
            return hits[0]
        if hits:
            options = ", ".join(f"'{g.name}.{label}'" for g, _ in hits)
            raise RovlabError(
                f"signal {label!r} is ambiguous: it is in groups "
                f"{', '.join(g.name for g, _ in hits)}; write {options}"
            )
        raise RovlabError(
            f"no signal {label!r}; available: {', '.join(self.signal_names) or 'none'} "
            "(a label unique across groups may be given without its group)"
        )

    def signal(self, label: str) -> np.ndarray:
        """Samples of one signal.

        Parameters
        ----------
        label : str
            A label that occurs in exactly one group (``"u"``, ``"T1"``), or ``"group.label"``
            (``"reference.x"``).

        Returns
        -------
        numpy.ndarray, shape (n_time,)
            A read-only view.

        Raises
        ------
        RovlabError
            The label is ambiguous (the message gives the qualified names) or missing (the
            message lists every available signal).
        """
        group, j = self._locate(label)
        return group.values[:, j]

    def __getitem__(self, label: str) -> np.ndarray:
        """Same as :meth:`signal`."""
        return self.signal(label)

    # a result is not a sequence: make iter(result) fail clearly instead of calling
    # __getitem__(0)
    __iter__ = None  # type: ignore[assignment]

    def unit(self, label: str) -> str:
        """Unit of a signal, looked up like :meth:`signal`."""
        group, j = self._locate(label)
        return group.units[j]

    def __contains__(self, label: object) -> bool:
        if not isinstance(label, str):
            return False
        try:
            self._locate(label)
        except RovlabError:
            return False
        return True

    # ------------------------------------------------------------------ dunder

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SimResult):
            return NotImplemented
        return (
            self.time.shape == other.time.shape
            and bool(np.array_equal(self.time, other.time))
            and list(self.groups) == list(other.groups)
            and all(self.groups[k] == other.groups[k] for k in self.groups)
            and dict(self.provenance) == dict(other.provenance)
            and self.events == other.events
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        span = f"{self.time[0]:g}..{self.time[-1]:g} s"
        groups = ", ".join(f"{g.name}[{g.n_signals}]" for g in self.groups.values())
        return (
            f"SimResult(n_time={self.n_time}, time={span}, groups=({groups}), "
            f"provenance={dict(self.provenance)!r}, events={len(self.events)})"
        )

    def __reduce__(self):  # transport (Dask), not storage; goes through validation again
        return (
            type(self),
            (self.time, dict(self.groups), dict(self.provenance), self.events),
        )

    # ------------------------------------------------------------------ conversions

    def to_dataset(self):
        """Convert to an :class:`xarray.Dataset` (the layout of the netCDF file).

        Returns
        -------
        xarray.Dataset
            Coordinate ``time`` (attribute ``units="s"``); one data variable per group with
            dims ``("time", "<group>_signal")``, the labels as the ``<group>_signal``
            coordinate, the units as the ``<group>_units`` coordinate and as the variable's
            ``units`` attribute (JSON list string).  ``attrs`` holds the provenance plus
            ``rovlab_result_format``, ``rovlab_groups`` and ``rovlab_events``.  The arrays are
            copies and writable.
        """
        import xarray as xr

        coords: dict[str, Any] = {
            "time": ("time", self.time.copy(), {"units": "s", "long_name": "time"}),
        }
        data_vars: dict[str, Any] = {}
        for g in self.groups.values():
            dim = f"{g.name}_signal"
            coords[dim] = (dim, np.array(g.labels, dtype=str))
            coords[f"{g.name}_units"] = (dim, np.array(g.units, dtype=str))
            data_vars[g.name] = (
                ("time", dim),
                g.values.copy(),
                {"units": json.dumps(list(g.units))},
            )
        attrs: dict[str, Any] = dict(self.provenance)
        attrs["rovlab_result_format"] = RESULT_FORMAT
        attrs["rovlab_groups"] = json.dumps(list(self.groups))
        attrs["rovlab_events"] = json.dumps(list(self.events))
        return xr.Dataset(data_vars=data_vars, coords=coords, attrs=attrs)

    @classmethod
    def from_dataset(cls, ds) -> SimResult:
        """Rebuild a result from a dataset made by :meth:`to_dataset` (or read from netCDF).

        Parameters
        ----------
        ds : xarray.Dataset

        Returns
        -------
        SimResult

        Raises
        ------
        RovlabError
            The dataset is not in the rovlab result layout (the message says what is missing).
        """
        attrs = dict(ds.attrs)
        fmt = attrs.pop("rovlab_result_format", None)
        if fmt is None:
            raise RovlabError(
                "not a rovlab result: attribute 'rovlab_result_format' is missing"
            )
        if int(fmt) != RESULT_FORMAT:
            raise RovlabError(
                f"rovlab result format {int(fmt)} is not supported (this rovlab reads format "
                f"{RESULT_FORMAT}); use the rovlab version that wrote the file"
            )
        try:
            names = json.loads(attrs.pop("rovlab_groups", "null"))
            events = json.loads(attrs.pop("rovlab_events", "[]"))
        except (TypeError, json.JSONDecodeError) as exc:
            raise RovlabError(f"rovlab result: bad group or event attribute ({exc})") from None
        if names is None:
            names = [str(v) for v in ds.data_vars]
        if "time" not in ds.coords:
            raise RovlabError("rovlab result: coordinate 'time' is missing")
        groups = []
        for name in names:
            dim = f"{name}_signal"
            if name not in ds.data_vars:
                raise RovlabError(f"rovlab result: signal group variable {name!r} is missing")
            var = ds[name]
            if var.dims != ("time", dim):
                raise RovlabError(
                    f"rovlab result: variable {name!r} has dims {var.dims}, expected "
                    f"('time', {dim!r})"
                )
            if f"{name}_units" not in ds.coords:
                raise RovlabError(f"rovlab result: coordinate '{name}_units' is missing")
            labels = tuple(str(s) for s in ds[dim].values.tolist())
            units = tuple(str(s) for s in ds[f"{name}_units"].values.tolist())
            groups.append(SignalGroup(name, np.asarray(var.values), labels, units))
        provenance = {
            k: (v.item() if isinstance(v, np.generic) else v) for k, v in attrs.items()
        }
        provenance = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in provenance.items()}
        return cls(np.asarray(ds["time"].values), groups, provenance, tuple(events))

    def to_dataframe(self):
        """Convert to a :class:`pandas.DataFrame`.

        Returns
        -------
        pandas.DataFrame
            Index ``time`` (s); one ``float64`` column per signal named ``"group.label"``.
            ``df.attrs["units"]`` maps each column to its unit and ``df.attrs["provenance"]``
            holds the provenance.  The data are a writable copy.
        """
        import pandas as pd

        columns = list(self.signal_names)
        if self.groups:
            data = np.hstack([g.values for g in self.groups.values()])
        else:
            data = np.empty((self.n_time, 0))
        df = pd.DataFrame(data, index=pd.Index(self.time.copy(), name="time"), columns=columns)
        df.attrs["units"] = {
            f"{g.name}.{lab}": unit
            for g in self.groups.values()
            for lab, unit in zip(g.labels, g.units)
        }
        df.attrs["provenance"] = dict(self.provenance)
        return df

    # ------------------------------------------------------------------ files

    def to_netcdf(self, path: str | os.PathLike[str]) -> Path:
        """Write the result as netCDF-4 (engine h5netcdf), atomically.

        This is the lossless format: :meth:`from_netcdf` gives back an equal result.

        Parameters
        ----------
        path : str or path-like
            Target file (``.nc``); its directory must exist.

        Returns
        -------
        pathlib.Path
        """
        ds = self.to_dataset()
        # Values are finite by construction, so no fill value is needed; leaving xarray's
        # default NaN _FillValue out keeps the file plain for other readers.
        encoding = {name: {"_FillValue": None} for name in ds.data_vars}
        encoding["time"] = {"_FillValue": None}
        _require_h5py()

        def _write(tmp: Path) -> None:
            # built in memory and written with plain file I/O: HDF5 writing to a full disk leaves
            # a file object whose later clean-up crashes the process (segfault) instead of
            # raising; this way a full disk is an ordinary OSError (ENOSPC) from ``write``
            data = ds.to_netcdf(None, engine="h5netcdf", encoding=encoding)
            with open(tmp, "wb") as fh:
                fh.write(data)

        return atomic_write(path, _write)

    @classmethod
    def from_netcdf(cls, path: str | os.PathLike[str]) -> SimResult:
        """Read a result written by :meth:`to_netcdf`.

        Parameters
        ----------
        path : str or path-like

        Returns
        -------
        SimResult
            Equal (``==``) to the result that was written.

        Raises
        ------
        RovlabError
            The file is missing or not a rovlab result.
        """
        import xarray as xr

        _require_h5py()
        path = Path(path)
        if not path.is_file():
            raise RovlabError(f"cannot read result {path}: no such file")
        try:
            with xr.open_dataset(
                path, engine="h5netcdf", decode_times=False, decode_timedelta=False
            ) as ds:
                ds.load()
                return cls.from_dataset(ds)
        except RovlabError as exc:
            raise RovlabError(f"{path}: {exc}") from None
        except (OSError, ValueError) as exc:
            raise RovlabError(f"cannot read result {path}: {exc}") from None

    def _csv_header_lines(self) -> list[str]:
        lines = [
            f"# rovlab simulation result (rovlab_result_format {RESULT_FORMAT}); "
            "columns group.label[unit], time in s"
        ]
        lines += [f"# {k}: {v}" for k, v in self.provenance.items()]
        lines += [f"# event[{i}]: {e}" for i, e in enumerate(self.events)]
        return lines

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the result as CSV, atomically (format in the module docstring).

        Parameters
        ----------
        path : str or path-like
            Target file (``.csv``); its directory must exist.

        Returns
        -------
        pathlib.Path

        Notes
        -----
        Read it back with ``pandas.read_csv(path, comment="#", index_col=0)``.  Floats are
        written in shortest round-trip form (``repr``), so a correctly rounding parser recovers
        them exactly; :meth:`to_netcdf` is the format guaranteed to be lossless.
        """
        df = self.to_dataframe()
        df.columns = [
            f"{g.name}.{lab}[{unit}]"
            for g in self.groups.values()
            for lab, unit in zip(g.labels, g.units)
        ]
        header = "\n".join(self._csv_header_lines()) + "\n"

        def _write(tmp: Path) -> None:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                fh.write(header)
                df.to_csv(fh, index=True, index_label="time", lineterminator="\n")

        return atomic_write(path, _write)

    def to_mat(self, path: str | os.PathLike[str]) -> Path:
        """Write the result as a MATLAB ``.mat`` file (format 5), atomically.

        Parameters
        ----------
        path : str or path-like
            Target file (``.mat``); its directory must exist.

        Returns
        -------
        pathlib.Path

        Notes
        -----
        Variables: ``time`` (n_time x 1), ``<group>`` (n_time x n_signals), ``<group>_labels``
        and ``<group>_units`` (1 x n_signals cell of char), ``provenance`` (struct),
        ``events`` (n_events x 1 cell).
        """
        from scipy.io import savemat

        mdict: dict[str, Any] = {"time": self.time.reshape(-1, 1).copy()}
        for g in self.groups.values():
            mdict[g.name] = g.values.copy()
            mdict[f"{g.name}_labels"] = _cellstr(g.labels).reshape(1, -1)
            mdict[f"{g.name}_units"] = _cellstr(g.units).reshape(1, -1)
        mdict["provenance"] = dict(self.provenance)
        mdict["events"] = _cellstr(self.events).reshape(-1, 1)

        def _write(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                savemat(fh, mdict, long_field_names=True, do_compression=True)

        return atomic_write(path, _write)

    def save(
        self,
        out_dir: str | os.PathLike[str],
        formats: Iterable[str] = ("nc", "csv", "mat"),
        *,
        stem: str = "result",
    ) -> dict[str, Path]:
        """Write the result in several formats into one directory.

        All files are first written under temporary names; they are moved into place only
        after every format was written, so a failure leaves none of them changed.

        Parameters
        ----------
        out_dir : str or path-like
            Output directory, created (with parents) if missing.
        formats : iterable of {"nc", "csv", "mat"}, default ("nc", "csv", "mat")
            Formats to write.
        stem : str, default "result"
            File name without extension (``result.nc``, ``result.csv``, ``result.mat``).

        Returns
        -------
        dict of str to pathlib.Path
            Format -> written path, in the order requested.

        Raises
        ------
        RovlabError
            An unknown format (the message lists the known ones) or a failed write.
        """
        if isinstance(formats, str):
            formats = (formats,)
        wanted = list(dict.fromkeys(formats))
        unknown = [f for f in wanted if f not in _FORMATS]
        if unknown:
            raise RovlabError(
                f"unknown result format(s) {', '.join(map(repr, unknown))}; known: "
                f"{', '.join(_FORMATS)}"
            )
        if not wanted:
            raise RovlabError("save: no formats requested")
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {fmt: out / f"{stem}.{fmt}" for fmt in wanted}
        with contextlib.ExitStack() as stack:
            for fmt, final in paths.items():
                tmp = stack.enter_context(atomic_write(final))
                # Each to_* writes its own atomic file at tmp; the outer context then moves
                # all of them into place together once every format succeeded.
                getattr(self, _FORMATS[fmt])(tmp)
        return paths


def _require_h5py() -> None:
    """Fail early and clearly when the HDF5 library behind h5netcdf is missing."""
    try:
        import h5netcdf  # noqa: F401
        import h5py  # noqa: F401
    except ImportError as exc:
        raise RovlabError(
            f"netCDF results need h5netcdf and h5py ({exc}); install them with "
            "'pip install h5netcdf h5py', or save as CSV or .mat instead"
        ) from None


def _cellstr(strings: Iterable[str]) -> np.ndarray:
    """A 1-D object array of str, which :func:`scipy.io.savemat` writes as a cell array."""
    items = list(strings)
    arr = np.empty(len(items), dtype=object)
    for i, s in enumerate(items):
        arr[i] = s
    return arr

"""Tests of rovlab.sim.result (SimResult, SignalGroup) and rovlab._io."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pandas as pd
import pytest
import scipy.io

from rovlab.errors import RovlabError
from rovlab._io import (
    atomic_directory,
    atomic_write,
    atomic_write_json,
    atomic_write_many,
    atomic_write_text,
    hash_files,
    json_text,
)
from rovlab.sim.result import SignalGroup, SimResult

STATE_LABELS = ("u", "v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi")
STATE_UNITS = ("m/s",) * 3 + ("rad/s",) * 3 + ("m",) * 3 + ("rad",) * 3
PROVENANCE = {
    "rovlab_version": "0.1.0",
    "vehicle_name": "RRC ROV II",
    "vehicle_sha256": "ab" * 32,
    "seed": 42,
    "controller": "LaguerreMPC",
    "scenario": "step_heading",
    "dt": 0.05,
    "created_by": "pytest",
}
EVENTS = ("t=0.20 s: thruster T1 saturated", "t=0.35 s: thruster T1 back in range")


def make_result(n: int = 9, seed: int = 0) -> SimResult:
    rng = np.random.default_rng(seed)
    time = np.arange(n) * 0.05
    state = SignalGroup("state", rng.normal(size=(n, 12)), STATE_LABELS, STATE_UNITS)
    ref = SignalGroup("reference", rng.normal(size=(n, 2)), ("x", "psi"), ("m", "rad"))
    # values that are hard for text formats: tiny, huge, negative zero, many digits
    thrust_vals = rng.normal(size=(n, 4)) * np.array([1e-300, 1e300, 1.0, 1 / 3])
    thrust_vals[0, 2] = -0.0
    thrust = SignalGroup("thrust", thrust_vals, ("T1", "T2", "T3", "T4"), ("N",) * 4)
    tau = SignalGroup("tau", rng.normal(size=(n, 2)), ("N", "K"), ("N m", "N m"))
    return SimResult(time, {g.name: g for g in (state, ref, thrust, tau)}, PROVENANCE, EVENTS)


@pytest.fixture
def result() -> SimResult:
    return make_result()


# ---------------------------------------------------------------------- netCDF


def test_netcdf_round_trip_is_exact(result, tmp_path):
    path = result.to_netcdf(tmp_path / "r.nc")
    back = SimResult.from_netcdf(path)
    assert back == result
    assert np.array_equal(back.time, result.time)
    assert list(back.groups) == ["state", "reference", "thrust", "tau"]
    for name, group in result.groups.items():
        assert back.groups[name].labels == group.labels
        assert back.groups[name].units == group.units
        # bitwise equality, including -0.0 and extreme exponents
        assert back.groups[name].values.tobytes() == group.values.tobytes()
    assert dict(back.provenance) == PROVENANCE
    assert all(type(back.provenance[k]) is type(v) for k, v in PROVENANCE.items())
    assert back.events == EVENTS
    assert not back.groups["state"].values.flags.writeable


def test_dataset_layout(result):
    ds = result.to_dataset()
    assert ds["state"].dims == ("time", "state_signal")
    assert tuple(ds["state_signal"].values.tolist()) == STATE_LABELS
    assert tuple(ds["state_units"].values.tolist()) == STATE_UNITS
    assert json.loads(ds["thrust"].attrs["units"]) == ["N"] * 4
    assert ds["time"].attrs["units"] == "s"
    for key, value in PROVENANCE.items():
        assert ds.attrs[key] == value
    assert all(isinstance(v, (str, int, float)) for v in ds.attrs.values())
    # the dataset is a copy: editing it cannot change the result
    ds["state"].values[0, 0] = 1e6
    assert result["u"][0] != 1e6


def test_from_netcdf_rejects_foreign_file(tmp_path):
    import xarray as xr

    path = tmp_path / "foreign.nc"
    xr.Dataset({"a": ("t", np.arange(3.0))}).to_netcdf(path, engine="h5netcdf")
    with pytest.raises(RovlabError, match="rovlab_result_format"):
        SimResult.from_netcdf(path)
    with pytest.raises(RovlabError, match="no such file"):
        SimResult.from_netcdf(tmp_path / "missing.nc")


# ---------------------------------------------------------------------- CSV


def test_csv_parses_back_with_pandas(result, tmp_path):
    path = result.to_csv(tmp_path / "r.csv")
    df = pd.read_csv(path, comment="#", index_col=0)
    assert df.index.name == "time"
    expected_cols = [
        f"{g.name}.{lab}[{unit}]"
        for g in result.groups.values()
        for lab, unit in zip(g.labels, g.units)
    ]
    assert list(df.columns) == expected_cols
    assert "state.u[m/s]" in df.columns and "tau.N[N m]" in df.columns
    np.testing.assert_allclose(df.index.to_numpy(), result.time, rtol=1e-12, atol=0)
    np.testing.assert_allclose(
        df.to_numpy(), result.to_dataframe().to_numpy(), rtol=1e-12, atol=0
    )
    np.testing.assert_allclose(df["thrust.T1[N]"], result["T1"], rtol=1e-12, atol=0)


def test_csv_has_provenance_comment_block(result, tmp_path):
    lines = result.to_csv(tmp_path / "r.csv").read_text(encoding="utf-8").splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    first_data = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    assert all(ln.startswith("#") for ln in lines[:first_data])  # one leading block
    assert lines[first_data].startswith("time,state.u[m/s],")
    for key, value in PROVENANCE.items():
        assert f"# {key}: {value}" in comments
    assert f"# event[0]: {EVENTS[0]}" in comments
    parsed = dict(ln[2:].split(": ", 1) for ln in comments[1:])
    assert parsed["seed"] == "42" and float(parsed["dt"]) == 0.05


# ---------------------------------------------------------------------- MAT


def test_mat_loads_with_shapes_and_labels(result, tmp_path):
    path = result.to_mat(tmp_path / "r.mat")
    m = scipy.io.loadmat(path)
    assert m["time"].shape == (result.n_time, 1)
    np.testing.assert_array_equal(m["time"][:, 0], result.time)
    for name, group in result.groups.items():
        assert m[name].shape == (result.n_time, group.n_signals)
        np.testing.assert_array_equal(m[name], group.values)
        assert m[f"{name}_labels"].shape == (1, group.n_signals)
        assert [str(c[0]) for c in m[f"{name}_labels"][0]] == list(group.labels)
        assert [str(c[0]) for c in m[f"{name}_units"][0]] == list(group.units)
    s = scipy.io.loadmat(path, simplify_cells=True)
    assert s["provenance"] == PROVENANCE
    assert list(s["events"]) == list(EVENTS)


# ---------------------------------------------------------------------- save


def test_save_writes_all_formats(result, tmp_path):
    out = tmp_path / "run" / "one"
    paths = result.save(out)
    assert paths == {
        "nc": out / "result.nc",
        "csv": out / "result.csv",
        "mat": out / "result.mat",
    }
    assert sorted(p.name for p in out.iterdir()) == ["result.csv", "result.mat", "result.nc"]
    assert SimResult.from_netcdf(paths["nc"]) == result
    assert result.save(out, formats=("csv",)) == {"csv": out / "result.csv"}


def test_save_rejects_unknown_format_and_writes_nothing(result, tmp_path):
    with pytest.raises(RovlabError, match="'xlsx'.*known: nc, csv, mat"):
        result.save(tmp_path, formats=("nc", "xlsx"))
    assert list(tmp_path.iterdir()) == []


def test_save_failure_in_one_format_changes_no_file(result, tmp_path, monkeypatch):
    result.save(tmp_path, formats=("nc", "csv"))
    old = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    newer = make_result(seed=1)

    def broken(self, path):
        raise OSError("disk full")

    monkeypatch.setattr(SimResult, "to_mat", broken)
    with pytest.raises(OSError, match="disk full"):
        newer.save(tmp_path)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == old


# ---------------------------------------------------------------------- lookup


def test_signal_lookup_unique_label(result):
    np.testing.assert_array_equal(result.signal("u"), result.groups["state"].values[:, 0])
    np.testing.assert_array_equal(result["T3"], result.groups["thrust"].values[:, 2])
    assert result["T3"].shape == (result.n_time,)
    assert result.unit("T3") == "N"
    assert "u" in result and "nope" not in result


def test_signal_lookup_disambiguated(result):
    np.testing.assert_array_equal(result["reference.x"], result.groups["reference"].values[:, 0])
    np.testing.assert_array_equal(result["state.x"], result.groups["state"].values[:, 6])
    with pytest.raises(RovlabError, match=r"ambiguous.*'state\.x'.*'reference\.x'"):
        result["x"]


def test_signal_lookup_missing_lists_names(result):
    with pytest.raises(RovlabError) as info:
        result.signal("surge")
    msg = str(info.value)
    assert "'surge'" in msg
    for name in ("state.u", "reference.psi", "thrust.T4", "tau.K"):
        assert name in msg
    with pytest.raises(RovlabError, match="no signal group 'thrusters'.*state, reference"):
        result["thrusters.T1"]
    with pytest.raises(RovlabError, match="no signal 'T9'.*T1, T2, T3, T4"):
        result["thrust.T9"]


# ---------------------------------------------------------------------- immutability


def test_values_and_time_are_read_only(result):
    with pytest.raises(ValueError):
        result.groups["state"].values[0, 0] = 1.0
    with pytest.raises(ValueError):
        result["u"][0] = 1.0
    with pytest.raises(ValueError):
        result.time[0] = -1.0
    with pytest.raises(TypeError):
        result.groups["extra"] = result.groups["state"]
    with pytest.raises(TypeError):
        result.provenance["seed"] = 7
    with pytest.raises(AttributeError):
        result.time = np.zeros(3)
    with pytest.raises(AttributeError):
        result.groups["state"].labels = ("a",)


def test_inputs_are_copied():
    vals = np.zeros((3, 1))
    t = np.array([0.0, 0.1, 0.2])
    res = SimResult(t, [SignalGroup("state", vals, ("u",), ("m/s",))])
    vals[0, 0] = 5.0
    t[0] = -1.0
    assert res["u"][0] == 0.0 and res.time[0] == 0.0


def test_pickle_for_transport_keeps_result_read_only(result):
    back = pickle.loads(pickle.dumps(result))
    assert back == result
    assert not back.groups["thrust"].values.flags.writeable
    assert not back.time.flags.writeable


def test_dataframe(result):
    df = result.to_dataframe()
    assert df.index.name == "time"
    assert list(df.columns) == list(result.signal_names)
    np.testing.assert_array_equal(df["reference.psi"], result["reference.psi"])
    assert df.attrs["units"]["tau.N"] == "N m"
    assert df.attrs["provenance"]["seed"] == 42


# ---------------------------------------------------------------------- validation


def _group(name="state", n=3, labels=("u", "v"), units=("m/s", "m/s"), values=None):
    if values is None:
        values = np.zeros((n, len(labels)))
    return SignalGroup(name, values, labels, units)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"labels": ("u", "u")}, "'state'.*label 'u' appears more than once"),
        ({"values": np.zeros((3, 3))}, "'state'.*3 columns but 2 labels"),
        ({"units": ("m/s",)}, "'state'.*2 columns but 1 units"),
        ({"units": "m/s"}, "units must be a sequence"),
        ({"values": np.zeros(3)}, "'state'.*2-D"),
        ({"values": np.array([[0.0, 1.0], [np.nan, 0.0], [0.0, 0.0]])},
         "'state'.*non-finite.*row 1.*'u'"),
        ({"values": np.array([[0.0, np.inf]] * 3)}, "'state'.*non-finite.*'v'"),
        ({"labels": ("u", "state.v")}, "'state'.*label 'state.v' is not allowed"),
        ({"labels": ("u", "v w")}, "label 'v w' is not allowed"),
        ({"units": ("m/s", "m,s")}, "unit 'm,s'"),
        ({"name": "2state"}, "group name '2state' is not allowed"),
        ({"name": "time"}, "'time' is reserved"),
        ({"name": "state_units"}, "'state_units' is reserved"),
    ],
)
def test_signal_group_validation(kwargs, pattern):
    with pytest.raises(RovlabError, match=pattern):
        _group(**kwargs)


def test_result_validation_row_count_names_group():
    with pytest.raises(RovlabError, match="signal group 'thrust'.*4 rows but time has 3"):
        SimResult(
            np.arange(3.0),
            {"state": _group(), "thrust": _group("thrust", n=4, labels=("T1",), units=("N",))},
        )


@pytest.mark.parametrize(
    ("time", "pattern"),
    [
        ([0.0, 0.1, 0.1], r"strictly increasing.*time\[2\]"),
        ([0.0, 0.2, 0.1], r"strictly increasing.*time\[2\]"),
        ([0.0, np.nan, 0.2], r"time\[1\].*not finite"),
        (np.zeros((3, 1)), "1-D"),
    ],
)
def test_result_validation_time(time, pattern):
    with pytest.raises(RovlabError, match=pattern):
        SimResult(time, {"state": _group()})


@pytest.mark.parametrize(
    ("provenance", "pattern"),
    [
        ({"seed": 2**70}, "'seed'.*64-bit"),
        ({"deterministic": True}, "'deterministic'.*booleans"),
        ({"dt": float("nan")}, "'dt'.*finite"),
        ({"vehicle": ["a"]}, "'vehicle'.*str, int or float"),
        ({"bad key": "x"}, "key 'bad key'"),
        ({"rovlab_groups": "x"}, "reserved"),
        ({"note": "two\nlines"}, "line breaks"),
    ],
)
def test_result_validation_provenance(provenance, pattern):
    with pytest.raises(RovlabError, match=pattern):
        SimResult(np.arange(3.0), {"state": _group()}, provenance)


def test_result_validation_group_key_mismatch():
    with pytest.raises(RovlabError, match="key 'thrust' does not match.*'state'"):
        SimResult(np.arange(3.0), {"thrust": _group()})


def test_numpy_provenance_scalars_become_python():
    res = SimResult(np.arange(3.0), [_group()], {"seed": np.int64(3), "dt": np.float32(0.5)})
    assert type(res.provenance["seed"]) is int and res.provenance["seed"] == 3
    assert type(res.provenance["dt"]) is float and res.provenance["dt"] == 0.5


# ---------------------------------------------------------------------- io_atomic


def test_atomic_write_failure_leaves_no_file(tmp_path):
    target = tmp_path / "out.txt"

    def writer(tmp):
        tmp.write_text("half")
        raise RuntimeError("writer broke")

    with pytest.raises(RuntimeError, match="writer broke"):
        atomic_write(target, writer)
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_failure_keeps_old_file(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old content")
    with pytest.raises(RuntimeError):
        with atomic_write(target) as tmp:
            tmp.write_text("new, half")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old content"
    assert list(tmp_path.iterdir()) == [target]


def test_atomic_write_success_replaces_and_keeps_suffix(tmp_path):
    target = tmp_path / "fig.png"
    target.write_text("old")
    seen = []

    def writer(tmp):
        seen.append(tmp)
        tmp.write_text("new")

    assert atomic_write(target, writer) == target
    assert target.read_text() == "new"
    assert seen[0].parent == tmp_path and seen[0].suffix == ".png" and seen[0] != target
    assert list(tmp_path.iterdir()) == [target]


def test_atomic_write_errors(tmp_path):
    with pytest.raises(RovlabError, match="does not exist"):
        atomic_write(tmp_path / "nope" / "f.txt", lambda tmp: tmp.write_text("x"))
    with pytest.raises(RovlabError, match="without creating"):
        atomic_write(tmp_path / "f.txt", lambda tmp: None)
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_many_writes_all_and_returns_their_manifest_records(tmp_path):
    (tmp_path / "cases").mkdir()
    (tmp_path / "cases" / "a.json").write_text("old")
    files = {"cases/a.json": '{"a": 1}\n', "cases/b.json": b"\x00\x01", "top.txt": "t\u00e9\r\n"}
    rec = atomic_write_many(tmp_path, files)
    for rel, data in files.items():
        assert (tmp_path / rel).read_bytes() == (data.encode() if isinstance(data, str) else data)
    # the records equal what the manifest would get by reading the files back
    assert rec == hash_files(tmp_path, list(files))
    assert sorted(p.name for p in (tmp_path / "cases").iterdir()) == ["a.json", "b.json"]  # no temporaries
    with pytest.raises(RovlabError, match="does not exist"):
        atomic_write_many(tmp_path, {"x.txt": "x", "nope/y.txt": "y"})
    assert not (tmp_path / "x.txt").exists()  # refused before anything was moved into place
    (tmp_path / "d.json").mkdir()
    with pytest.raises(RovlabError, match="a directory of that name"):
        atomic_write_many(tmp_path, {"d.json": "x"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cases", "d.json", "top.txt"]


def test_atomic_write_many_on_a_full_disk_keeps_the_files_that_fitted(tmp_path, monkeypatch):
    import builtins
    import errno

    real_open = builtins.open
    opened = []

    def full_after_two(path, mode="r", *a, **k):
        if "x" in mode:
            opened.append(path)
            if len(opened) == 3:
                raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real_open(path, mode, *a, **k)

    monkeypatch.setattr(builtins, "open", full_after_two)
    with pytest.raises(OSError) as info:
        atomic_write_many(tmp_path, {f"c{i}.json": f"{i}" for i in range(5)})
    monkeypatch.setattr(builtins, "open", real_open)
    assert info.value.errno == errno.ENOSPC
    assert sorted(info.value.written) == ["c0.json", "c1.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c0.json", "c1.json"]  # whole, no temporaries
    assert [(tmp_path / f"c{i}.json").read_text() for i in range(2)] == ["0", "1"]


def test_atomic_write_many_interrupted_or_refused_leaves_no_temporary(tmp_path, monkeypatch):
    import builtins
    import os

    real_open, real_replace = builtins.open, os.replace
    calls = []

    def interrupted(path, mode="r", *a, **k):
        fh = real_open(path, mode, *a, **k)
        if "x" in mode:
            calls.append(path)
            if len(calls) == 2:
                fh.close()
                raise KeyboardInterrupt  # after the temporary exists, before it is written
        return fh

    monkeypatch.setattr(builtins, "open", interrupted)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_many(tmp_path, {"a.json": "1", "b.json": "2", "c.json": "3"})
    monkeypatch.setattr(builtins, "open", real_open)
    assert list(tmp_path.iterdir()) == []

    def refuse_second(src, dst):
        if str(dst).endswith("b.json"):
            raise PermissionError(13, "Permission denied", str(dst))
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", refuse_second)
    with pytest.raises(PermissionError) as info:
        atomic_write_many(tmp_path, {"a.json": "1", "b.json": "2", "c.json": "3"})
    monkeypatch.setattr(os, "replace", real_replace)
    # what was moved into place before the refusal is reported, and nothing else is left
    assert sorted(info.value.written) == ["a.json"] and sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]
    for bad, match in (({"/abs.json": "x"}, "relative"), ({"../up.json": "x"}, "relative"),
                       ({"a.json": "1", "./a.json": "2"}, "twice")):
        with pytest.raises(RovlabError, match=match):
            atomic_write_many(tmp_path, bad)
    (tmp_path / "sub").mkdir()
    assert list(atomic_write_many(tmp_path, {"sub//d.json": "4"})) == ["sub/d.json"]


def test_json_text_plain_is_the_checked_text_or_its_error():
    rec = {"b": [1, 2.5, None, True], "a": {"z": "\u00e9", "y": {}}, "c": 1e-300}
    for indent in (2, None):
        assert json_text(rec, indent, plain=True) == json_text(rec, indent)
    # what the encoder cannot take goes through the checking walk: same text, or the named error
    assert json_text({"x": np.float64(1.5), "n": np.arange(2)}, plain=True) == json_text({"x": 1.5, "n": [0, 1]})
    with pytest.raises(RovlabError, match=r"\$\.m\[1\] is nan"):
        json_text({"m": [1.0, float("nan")]}, plain=True)


def test_atomic_write_text_and_json(tmp_path):
    p = atomic_write_text(tmp_path / "a.txt", "line1\r\nline2\n")
    assert p.read_bytes() == b"line1\r\nline2\n"
    q = atomic_write_json(
        tmp_path / "a.json",
        {"b": np.float64(1.5), "a": np.arange(3), "c": {"z": np.int32(2), "y": [np.bool_(True)]}},
    )
    text = q.read_text()
    assert text == json.dumps(
        {"a": [0, 1, 2], "b": 1.5, "c": {"y": [True], "z": 2}}, indent=2, sort_keys=True
    ) + "\n"


def test_atomic_write_json_rejects_nan_and_keeps_old(tmp_path):
    target = tmp_path / "m.json"
    target.write_text("{}\n")
    with pytest.raises(RovlabError, match=r"\$\.metrics\.iae\[1\] is nan"):
        atomic_write_json(target, {"metrics": {"iae": np.array([1.0, np.nan])}})
    with pytest.raises(RovlabError, match=r"\$\.x is inf"):
        atomic_write_json(target, {"x": float("inf")})
    assert target.read_text() == "{}\n"
    assert list(tmp_path.iterdir()) == [target]


def _old_output(tmp_path):
    # a folder an earlier rovlab run wrote: its manifest lists old.txt, so it may be replaced
    final = tmp_path / "report"
    with atomic_directory(final) as tmp:
        (tmp / "old.txt").write_text("old")
    return final


def test_atomic_directory_keeps_what_a_marker_alone_does_not_prove(tmp_path):
    # a marker without a manifest (rovlab before manifests) proves nothing about old.txt: refused,
    # and with overwrite=True old.txt is kept, moved into the new folder
    from rovlab._io import OUTPUT_MARKER

    final = tmp_path / "report"
    final.mkdir()
    (final / "old.txt").write_text("old")
    (final / OUTPUT_MARKER).write_text("")
    with pytest.raises(RovlabError, match="old.txt"):
        with atomic_directory(final):
            pass
    with atomic_directory(final, overwrite=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert (final / "old.txt").read_text() == "old" and (final / "new.txt").read_text() == "new"
    assert list(tmp_path.iterdir()) == [final]


def test_atomic_directory_success_replaces_old(tmp_path):
    from rovlab._io import OUTPUT_MARKER

    final = _old_output(tmp_path)
    with atomic_directory(final) as tmp:
        assert tmp != final and tmp.parent == tmp_path and tmp.is_dir()
        assert (final / "old.txt").exists()  # old stays readable while the new one is built
        (tmp / "new.txt").write_text("new")
    assert sorted(p.name for p in final.iterdir()) == sorted(["new.txt", OUTPUT_MARKER])
    assert list(tmp_path.iterdir()) == [final]


def test_atomic_directory_refuses_a_folder_it_did_not_write(tmp_path):
    final = tmp_path / "thesis"
    final.mkdir()
    (final / "thesis.tex").write_text("precious")
    with pytest.raises(RovlabError, match="did not write"):
        with atomic_directory(final):
            pass
    assert (final / "thesis.tex").read_text() == "precious"
    # an empty folder is fine
    empty = tmp_path / "empty"
    empty.mkdir()
    with atomic_directory(empty) as tmp:
        (tmp / "a.txt").write_text("a")
    assert (empty / "a.txt").exists()


def test_atomic_directory_exception_leaves_old_untouched(tmp_path):
    from rovlab._io import OUTPUT_MARKER

    final = _old_output(tmp_path)
    with pytest.raises(RuntimeError, match="build failed"):
        with atomic_directory(final) as tmp:
            (tmp / "half.txt").write_text("half")
            raise RuntimeError("build failed")
    assert sorted(p.name for p in final.iterdir()) == sorted(["old.txt", OUTPUT_MARKER])
    assert (final / "old.txt").read_text() == "old"
    assert list(tmp_path.iterdir()) == [final]  # no temporary directory left behind


def test_atomic_directory_exception_without_old_dir_leaves_nothing(tmp_path):
    with pytest.raises(KeyError):
        with atomic_directory(tmp_path / "new" / "dir"):
            raise KeyError("x")
    assert list(tmp_path.iterdir()) == []  # the parent it created is removed again

"""The coupling pipeline on the shipped vehicle: structure found by the algorithm, JSON, CLI."""

import json
import warnings

import numpy as np
import pytest

from rovlab.cli import main
from rovlab.coupling.analysis import analyze_vehicle, lowest_condition_frequency
from rovlab.coupling.block_dominance import offdiagonal_block_gain
from rovlab.errors import DesignError
from rovlab.model.vehicle import Vehicle
from rovlab.vehicles.spec import parse_vehicle, shipped_vehicle_path

OMEGA = np.logspace(-2, 2, 200)


@pytest.fixture(scope="module")
def an_tau_c(rov):
    return analyze_vehicle(rov, plant="tau_c", omega0=2.0, omega=OMEGA)


def test_edmunds_finds_the_longitudinal_lateral_split(an_tau_c):
    # a port-starboard symmetric vehicle decouples into {u, w, q} and {v, p, r}; nothing in the
    # code names these groups: the partition search has to find them
    sc = an_tau_c.scalings["edmunds"]
    outs, ins = sc.scaled_labels()
    groups = {frozenset(outs[i] for i in b) for b in sc.blocks}
    assert groups == {frozenset("uwq"), frozenset("vpr")}
    pairs = dict(zip(outs, ins))
    assert pairs["u"] == "tau_c1" and pairs["w"] == "tau_c3" and pairs["q"] == "tau_c5"
    # v/p with Y/K is a tie (a rank-1 sub-block); the tie-break keeps the natural v-Y, p-K
    assert pairs["r"] == "tau_c6" and pairs["v"] == "tau_c2" and pairs["p"] == "tau_c4"


def test_block_gain_falls_after_reordering(an_tau_c):
    sc = an_tau_c.scalings["edmunds"]
    before = offdiagonal_block_gain(an_tau_c.G, ((0, 1, 2), (3, 4, 5))).max()
    after = offdiagonal_block_gain(an_tau_c.scaled("edmunds"), sc.blocks).max()
    assert before > 1e-4 and after < 1e-2 * before


def test_without_products_of_inertia_the_blocks_decouple_exactly():
    # paper 001 Fig. 14 reaches ~1e-16: with Ixy = Iyz = 0 only round-off couples the blocks
    text = shipped_vehicle_path().read_text().replace("Ixy = -0.00016", "Ixy = 0.0").replace("Iyz = 0.0006", "Iyz = 0.0")
    v = Vehicle.from_spec(parse_vehicle(text)[0])
    an = analyze_vehicle(v, plant="tau_c", omega0=2.0, omega=OMEGA)
    sc = an.scalings["edmunds"]
    assert offdiagonal_block_gain(an.scaled("edmunds"), sc.blocks).max() < 1e-13


def test_rank_deficient_plant_reports_instead_of_inverting(an_tau_c):
    d = an_tau_c.to_dict()
    assert d["rank"] == 4 and d["condition_number"] is None and d["bauer_condition_number"] is None
    assert any("rank 4" in n for n in d["notes"])
    assert d["rga"]["pseudo_inverse_form"] is True
    with pytest.raises(DesignError, match="rank-deficient"):
        lowest_condition_frequency(an_tau_c)


def test_full_rank_plant_json(rov):
    an = analyze_vehicle(rov, plant="tau", omega0=10.0, omega=OMEGA)
    d = an.to_dict()
    L = np.array(d["rga"]["re"]) + 1j * np.array(d["rga"]["im"])
    assert np.allclose(L.sum(axis=0), 1) and np.allclose(L.sum(axis=1), 1)
    assert d["minimized_condition_number"] <= d["bauer_condition_number"] * (1 + 1e-9) <= d["condition_number"] * (1 + 1e-9)
    for k in ("edmunds", "one_norm", "perron_frobenius"):
        e = d[k]
        assert {"pre", "post", "output_order", "input_order", "scaled", "row_dominance", "column_dominance"} <= set(e)
        assert sorted(e["output_order"]) == list(range(6)) and sorted(e["input_order"]) == list(range(6))
    assert sum(len(b) for b in d["edmunds"]["blocks"]) == 6
    # Mees 1981: no PF-scaled row ratio exceeds the Perron root, and the rows of the irreducible
    # component that carries it all equal it (here P is reducible: the translational rows of the
    # generalised-force plant are exactly decoupled, ratio 0)
    rr = np.array(d["perron_frobenius"]["row_dominance"])
    lam = an.scalings["perron_frobenius"].info["lambda"]
    assert rr.max() == pytest.approx(lam, rel=1e-8) and (rr <= lam * (1 + 1e-8)).all()
    assert np.allclose(rr[3:], lam, rtol=1e-8) and np.allclose(rr[:3], 0, atol=1e-12)
    f = lowest_condition_frequency(an)
    assert OMEGA[0] <= f <= OMEGA[-1]
    json.dumps(d, allow_nan=False)


def test_actuated_channel_is_square_and_balanced_approximately(rov):
    an = analyze_vehicle(rov, plant="actuated", omega0=2.0, omega=OMEGA, blocks=(2, 2))
    assert an.G.shape[1:] == (4, 4) and an.rank == 4
    assert "edmunds" in an.scalings and any("total support" in n for n in an.notes)


def test_cli_analyze_vehicle_and_matrix(tmp_path, capsys):
    out = tmp_path / "an"
    assert main(["analyze", "--n-omega", "60", "--figures", "png", "--out", str(out)]) == 0
    d = json.loads((out / "analysis.json").read_text())
    assert {"rga", "rga_number", "condition_number", "edmunds", "one_norm", "perron_frobenius", "frequency"} <= set(d)
    for stem in ("nyquist_before", "nyquist_after_edmunds", "block_dominance", "rga_number", "step_scaled"):
        assert (out / "figures" / f"{stem}.png").exists(), stem
    assert not list((out / "figures").glob("*.pdf"))  # --figures png
    m = tmp_path / "g.csv"
    m.write_text(",a,b,c\nx,1.0,0.1+0.2j,0.05\ny,0.2,2.0,0.1\nz,0.01,0.3,0.7-0.1j\n")
    out2 = tmp_path / "an2"
    assert main(["analyze", "--matrix", str(m), "--blocks", "1,2", "--omega0", "1", "--out", str(out2)]) == 0
    d2 = json.loads((out2 / "analysis.json").read_text())
    assert d2["output_labels"] == ["x", "y", "z"] and d2["edmunds"]["blocks"] and "frequency" not in d2


@pytest.mark.parametrize("text, words", [("1,x\n2,3\n", "not a number"), ("1,2\n3\n", "ragged"),
                                         ("1,2,3\n4,5,6\n", "square"), ("0,0\n1,2\n", "all zero")])
def test_cli_bad_matrix_exits_2(tmp_path, capsys, text, words):
    m = tmp_path / "bad.csv"
    m.write_text(text)
    assert main(["analyze", "--matrix", str(m), "--out", str(tmp_path / "o")]) == 2
    assert words in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_cli_bad_blocks(tmp_path, capsys):
    assert main(["analyze", "--blocks", "2,2", "--out", str(tmp_path / "o")]) == 2
    assert "--blocks" in capsys.readouterr().err


@pytest.mark.parametrize("text", ["0,1\n1,0\n", "0,1\n1,1\n", "0,2,0\n0,0,3\n4,0,0\n"])
def test_cli_matrix_with_zero_diagonal(tmp_path, capsys, text):
    # inputs not listed in paired order: the pairing must find them, nothing may crash
    m = tmp_path / "perm.csv"
    m.write_text(text)
    out = tmp_path / "o"
    n = text.count("\n")
    assert main(["analyze", "--matrix", str(m), "--blocks", ",".join(["1"] * n), "--out", str(out)]) == 0
    d = json.loads((out / "analysis.json").read_text())
    assert (out / "figures" / "gain_maps.png").exists()
    # after pairing, every scaled diagonal gain is non-zero
    for k in ("edmunds", "perron_frobenius"):
        S = np.array(d[k]["scaled"])
        assert (np.diag(S) > 0).all(), k


def test_perron_frobenius_does_not_depend_on_the_column_order(tmp_path):
    from rovlab.coupling.analysis import analyze_response

    rng = np.random.default_rng(3)
    G = np.diag([3.0, 2.0, 5.0, 1.5]) + 0.2 * rng.random((4, 4))
    perm = [2, 0, 3, 1]
    outs, ins = ("a", "b", "c", "d"), ("p", "q", "r", "s")
    a = analyze_response(G, [1.0], omega0=1.0, output_labels=outs, input_labels=ins, blocks=(2, 2)).to_dict()
    b = analyze_response(G[:, perm], [1.0], omega0=1.0, output_labels=outs,
                         input_labels=tuple(ins[i] for i in perm), blocks=(2, 2)).to_dict()
    assert a["perron_root_db"] == pytest.approx(b["perron_root_db"])
    assert a["rga_number"] == pytest.approx(b["rga_number"])
    la = a["perron_frobenius"]["row_dominance"]
    assert np.allclose(sorted(la), sorted(b["perron_frobenius"]["row_dominance"]))


@pytest.mark.parametrize("name, text, words", [
    ("dup.csv", ",a,a\nx,1,2\ny,3,4\n", "unique"),
    ("big.csv", "1e300,1e300\n1e300,1e-300\n", "beyond the range the analysis can use"),
    ("span.csv", "1e100,1e100\n1e100,1e-120\n", "orders of magnitude"),
    ("lab.json", '{"re": [[1, 2], [3, 4]], "outputs": "ab"}', "list of strings"),
    ("bin.csv", None, "not a text file"),
])
def test_cli_more_bad_matrices(tmp_path, capsys, name, text, words):
    m = tmp_path / name
    if text is None:
        m.write_bytes(b"\xff\xfe\x00\x01\x89PNG")
    else:
        m.write_text(text)
    assert main(["analyze", "--matrix", str(m), "--blocks", "1,1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert words in err.replace("\n", " ") and "Traceback" not in err


def test_minimized_condition_number_over_a_frequency_stack(rov):
    from rovlab.coupling.analysis import plant_model
    from rovlab.coupling.conditioning import bauer_condition, minimized_condition_number
    from rovlab.coupling.frequency import frequency_grid, frequency_response

    sys, _, _ = plant_model(rov, "tau")
    G = frequency_response(sys, frequency_grid(1e-2, 1e2, 60))
    gam, _, _ = minimized_condition_number(G)
    assert np.isfinite(gam).all() and (gam >= 1 - 1e-12).all()
    assert (gam <= np.asarray(bauer_condition(G)[0]) * (1 + 1e-4)).all()


def test_auto_blocks_refused_on_a_rank_deficient_plant(an_tau_c):
    from rovlab.coupling.edmunds import edmunds_scaling
    from rovlab.errors import InputError

    with pytest.raises(InputError, match="block sizes"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the floored structural zeros
        edmunds_scaling(an_tau_c.G0, 2.0, blocks="auto")

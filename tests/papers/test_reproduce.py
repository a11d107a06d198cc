"""`rovlab reproduce --quick` end to end: every output exists and parses, and the claims that
can be checked at quick size hold.

Checked here: the H-infinity closed-loop norm is within gamma and the reduced order is 20; the
Edmunds blocks at 2 rad/s are the paper's up to its q/r labels; strip theory reproduces
M_qdot = 6.23 within 1 %; the tether's end force is positive and below the cable's weight;
Table 2's spreads are finite and PD only has the largest depth spread (the paper's ranking in
z); the same seed gives a byte-identical results.json; a failing run leaves no report folder.
"""

import csv
import json
import re

import numpy as np
import pytest

from rovlab.cli import main

ETA = ("x", "y", "z", "phi", "theta", "psi")


@pytest.fixture(scope="module")
def report(quick_report_folder):
    return quick_report_folder


def test_every_output_exists_and_parses(report):
    for f in ("index.html", "REPRODUCTION.md", "results.json", "timings.json"):
        assert (report / f).stat().st_size > 0
    res = json.loads((report / "results.json").read_text())
    timings = json.loads((report / "timings.json").read_text())
    from rovlab.studies import paper000, paper001

    assert set(timings) - {"total"} == ({f"paper001.{s.key}" for s in paper001.STAGES}
                                        | {f"paper000.{s.key}" for s in paper000.STAGES})
    html = (report / "index.html").read_text()
    imgs = re.findall(r"src='(figures/[^']+\.png)'", html)
    assert len(imgs) >= 10
    for img in imgs:
        assert (report / img).stat().st_size > 0
        assert (report / img.replace(".png", ".pdf")).stat().st_size > 0
    md = (report / "REPRODUCTION.md").read_text()
    for link in re.findall(r"\]\(((?:figures|tables)/[^)]+)\)", md):
        assert (report / link).exists(), link
    tables = list((report / "tables").glob("*.csv"))
    assert {t.stem for t in tables} >= {"added_mass", "table2", "hinf_reduction", "tether_force"}
    for t in tables:
        rows = list(csv.DictReader(t.open()))
        assert rows and all(len(r) == len(rows[0]) for r in rows)
    assert "## Paper 000" in md and "## Paper 001" in md and "errors" not in res


def test_results_json_has_the_required_keys_and_claims(report):
    res = json.loads((report / "results.json").read_text())
    assert res["seed"] == 3 and res["vehicle"] == "RRC ROV II" and res["rovlab_version"]
    p = res["paper001"]
    am = p["added_mass"]
    assert set(am) == {"X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot"}
    assert abs(am["M_qdot"]["rovlab"] - 6.23) / 6.23 < 0.01
    e = p["edmunds"]
    assert e["omega0"] == 2.0 and len(e["output_order"]) == 6 and len(e["input_order"]) == 6
    swap = {"q": "r", "r": "q"}
    paper_blocks = [{"p", "v", "q"}, {"u", "r", "w"}]
    ours = [set(b) for b in e["blocks"]]
    assert sorted(map(sorted, ours)) == sorted(sorted(swap.get(x, x) for x in b) for b in paper_blocks)
    h = p["hinf"]
    assert h["closed_loop_hinf_norm"] <= h["gamma"] * (1 + 1e-6)
    assert h["order_reduced"] == 20 < h["order_full"]
    fz = p["tether"]["fz_at_20m_drift"]
    assert 0 < fz < 300.0  # a hanging cable's end carries part of its weight (300 N)
    t2 = p["table2"]
    # the literal reading and the feasible one, each with its saturation and what it assumed
    assert t2["reported"] == "feasible" and {"literal", "feasible"} <= set(t2)
    for reading in ("literal", "feasible"):
        r = t2[reading]
        assert set(r["std_pose"]) == {"PD-Hinf", "PD-LQG/LTR", "PD"}
        for row in r["std_pose"].values():
            assert set(row) == set(ETA) and all(np.isfinite(v) and v >= 0 for v in row.values())
        assert set(r["saturated_fraction"]) == set(r["std_pose"])
        assert {"changes", "pull_z", "capacity", "why"} <= set(r["assumed"])
        assert sorted(r["ranking"]) == sorted(r["std_pose"])
    lit, feas = t2["literal"], t2["feasible"]
    # the literal reading asks more than the thrusters can lift, and they saturate for it
    assert lit["assumed"]["pull_z"] > lit["assumed"]["capacity"]
    assert max(lit["saturated_fraction"].values()) > 0.5
    # the feasible one: no controller saturates in more than 20 % of the samples, none sinks or
    # drifts away (final depth error within its spread, a few cm at most in x, y)
    assert max(feas["saturated_fraction"].values()) <= 0.2
    assert feas["assumed"]["changes"] and feas["assumed"]["pull_z"] < feas["assumed"]["capacity"]
    for c, err in feas["final_pose_error"].items():
        assert abs(err["z"]) < max(3 * feas["std_pose"][c]["z"], 0.01), (c, err)
        assert np.hypot(err["x"], err["y"]) < 0.05, (c, err)
    assert t2["paper_ranking"] == ["PD-LQG/LTR", "PD-Hinf", "PD"]
    # no controller ends beyond the spread the paper reports for it
    assert not any(t2["final_beyond_paper_spread"].values())


def test_paper000_results_and_claims(report):
    p = json.loads((report / "results.json").read_text())["paper000"]
    dom = p["dominance"]
    assert dom["omega0"] == 10.0
    for name in ("unscaled", "edmunds", "one_norm", "perron_frobenius"):
        assert dom[name]["row_2norm"] > 0 and dom[name]["col_2norm"] > 0
    # the paper's pattern: Edmunds and one-norm give the same dominance numbers
    assert dom["edmunds"]["row_2norm"] == pytest.approx(dom["one_norm"]["row_2norm"], rel=1e-6)
    # the paper's blocks at 10 rad/s: {surge, pitch, heave} | {yaw, sway, roll}
    assert sorted(map(sorted, p["edmunds"]["blocks"])) == [["p", "r", "v"], ["q", "u", "w"]]
    t1 = p["table1"]
    ctrls = t1["controllers"]
    assert set(ctrls) == {"MPC", "PID", "Fuzzy", "SMC", "P-PI"}
    for row in ctrls.values():
        assert set(row["two_norm"]) == {"u", "v", "w", "p", "q", "r"} and set(row["inf_norm"]) == set(row["two_norm"])
        assert row["inf_norm_total"] == pytest.approx(sum(row["inf_norm"].values()))
    # a ranking by each norm, consistent with the totals, and a verdict per norm against the claim
    for k in ("two_norm", "inf_norm"):
        totals = [ctrls[c][f"{k}_total"] for c in t1["ranking"][k]]
        assert sorted(t1["ranking"][k]) == sorted(ctrls) and totals == sorted(totals)
        assert t1["verdict"][k]["best"] == t1["ranking"][k][0]
    assert "two-norm" in t1["paper_claim"] and "infinity norm" in t1["paper_claim"]
    # both current limits with their causes, and how the reconstructed geometry moves them
    lim = p["current_limits"]
    assert 0 < lim["station_keeping"]["speed"] <= lim["station_keeping"]["best_heading_speed"]
    assert lim["stability"]["cause"] and lim["station_keeping"]["cause"]
    inclined = {g["dz"]: g for g in lim["geometry"] if g["group"] == "inclined"}
    assert inclined[0.1]["stability"] < lim["stability"]["speed"] < inclined[-0.1]["stability"]
    sweep = p["current_sweep"]
    assert [c["speed"] for c in sweep] == sorted(c["speed"] for c in sweep) and sweep[0]["speed"] == 0.0
    assert sweep[0]["stable"] and set(sweep[0]["hinf_norm"]) == {"u", "v", "w", "p", "q", "r"}
    lim = p["robust_limit_speed"]
    # consistent with the sweep: stable at every listed speed below the limit, not above it
    assert all(c["stable"] for c in sweep if c["speed"] < lim)
    for c in sweep:
        if c["speed"] > lim:  # beyond it: unstable, or robust stability lost
            assert not c["stable"] or (c["rs_margin"] is not None and c["rs_margin"] >= 1)
    assert 0 < p["mu_peak"]
    gs = p["gain_sweeps"]
    assert set(gs) == {"MPC", "PID", "SMC", "P-PI"}
    assert set(gs["MPC"]) == {"p", "N", "Tp", "alpha", "R"} and set(gs["PID"]) == {"Kp", "Ki", "Kd"}
    for per in gs.values():
        for pts in per.values():
            assert len(pts) >= 2 and all("value" in q and "two_norm" in q for q in pts)
    # the sweep ran on dask and kept its case files in the report
    assert len(list((report / "sweeps" / "pid" / "cases").glob("*.json"))) == 9
    # every scaling's MPC run keeps thrust and thrust rate within the bounds
    for run in p["scaling_mpc"]["runs"].values():
        assert run["max_abs_thrust_command"] <= 70.0 + 1e-9
        assert run["max_abs_thrust_rate_command"] <= max(p["scaling_mpc"]["rate_limit"]) * (1 + 1e-9)


def test_same_seed_gives_a_byte_identical_results_json(report, tmp_path):
    # without figures (half the run's time): results.json does not depend on them either
    again = tmp_path / "again"
    assert main(["reproduce", "--quick", "--seed", "3", "--figures", "none", "--out", str(again)]) == 0
    assert (again / "results.json").read_bytes() == (report / "results.json").read_bytes()
    assert not (again / "figures").exists() and not list(again.rglob("*.png")) and not list(again.rglob("*.pdf"))
    md, html = (again / "REPRODUCTION.md").read_text(), (again / "index.html").read_text()
    assert "figures/" not in md and "<img" not in html


def test_the_seed_reaches_the_noise(tmp_path, monkeypatch):
    from rovlab.studies import paper000, paper001

    monkeypatch.setattr(paper001, "STAGES", tuple(s for s in paper001.STAGES if s.key == "table2"))
    monkeypatch.setattr(paper000, "STAGES", ())
    t2 = []
    for seed in (1, 2):
        out = tmp_path / f"s{seed}"
        assert main(["reproduce", "--quick", "--seed", str(seed), "--figures", "none", "--out", str(out)]) == 0
        t2.append(json.loads((out / "results.json").read_text())["paper001"]["table2"])
    assert t2[0] != t2[1]


def test_report_tables_are_well_formed_and_free_of_code_reprs(report):
    md = (report / "REPRODUCTION.md").read_text()
    for line in md.splitlines():
        if line.startswith("| "):
            # six columns: a '|' inside a cell must be escaped
            assert len(re.findall(r"(?<!\\)\|", line)) == 7, line
    for text in (md, (report / "index.html").read_text()):
        assert "{'" not in text and "':" not in text  # no Python dict printed into the prose


def test_an_interrupted_run_leaves_no_report_and_bad_options_exit_2(tmp_path, monkeypatch):
    from rovlab.studies import paper000, paper001

    def interrupt(ctx):
        raise KeyboardInterrupt  # what Ctrl-C (and SIGTERM, see rovlab.cli.main) raise mid-stage

    monkeypatch.setattr(paper001, "STAGES", (paper001.STAGES[1], paper001.Stage("x", "x", interrupt)))
    monkeypatch.setattr(paper000, "STAGES", ())
    out = tmp_path / "broken"
    assert main(["reproduce", "--quick", "--out", str(out)]) == 130
    assert not out.exists() and not list(tmp_path.iterdir())
    assert main(["reproduce", "--only", "paper002", "--out", str(tmp_path / "b")]) == 2
    assert main(["reproduce", "--vehicle", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "c")]) == 2


def test_a_stage_that_cannot_be_done_is_reported_and_the_others_run(tmp_path, monkeypatch):
    from rovlab.errors import DesignError
    from rovlab.studies import paper001

    def cannot(ctx):
        raise DesignError("no gamma below the limit")

    def bug(ctx):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(paper001, "STAGES", (paper001.STAGES[1], paper001.Stage("hinf", "H-inf", cannot),
                                             paper001.Stage("lib", "lib", bug)))
    out = tmp_path / "partial"
    assert main(["reproduce", "--quick", "--only", "paper001", "--out", str(out)]) == 2
    res = json.loads((out / "results.json").read_text())
    assert res["errors"] == {"paper001.hinf": "no gamma below the limit",
                             "paper001.lib": "LinAlgError: Singular matrix"}
    assert "drag" in res["paper001"]
    assert "Stage failed" in (out / "REPRODUCTION.md").read_text()


@pytest.mark.parametrize("figures, img, pdf_link", [(("png", "pdf"), True, True), (("png",), True, False),
                                                    (("pdf",), False, True)])
def test_the_report_links_only_the_figure_formats_written(figures, img, pdf_link):
    from types import SimpleNamespace

    from rovlab.studies.reproduce import _html, _markdown
    from rovlab.studies.stage import StageOutput

    so = StageOutput({}, text="t")
    so.figures = [("fig_a", "Figure A")]
    sections = [("paper001", SimpleNamespace(key="a", title="A"), so, "paper001-a")]
    results = {"rovlab_version": "0", "vehicle": "V", "vehicle_sha256": "0" * 64, "seed": 0, "verdicts": []}
    html = _html(results, sections, False, figures)
    md = _markdown(results, sections, False, figures)
    assert ("<img src='figures/fig_a.png'" in html) == img
    assert ("figures/fig_a.pdf" in html) == pdf_link
    assert f"(figures/fig_a.{figures[0]})" in md

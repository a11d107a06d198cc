"""The report's frame: verdicts collected into results.json, the verdict table and the table of
contents at the top of REPRODUCTION.md and index.html, section ids that are unique and stable,
and well-formed Markdown tables.

Most tests run `rovlab.studies.reproduce.reproduce` over two made-up stages (a second each);
the last ones read the session's quick report (``quick_report``).
"""

import json
import re

import pytest

from rovlab.studies import paper000, paper001
from rovlab.studies.reproduce import _section_ids, reproduce
from rovlab.studies.stage import Stage, StageOutput, comparison_row, verdict_row

SEP = re.compile(r"(?<!\\)\|")


def _judged(ctx):
    out = StageOutput({"x": 1.0})
    out.comparisons = [comparison_row("gain | norm", ctx.paper(2.0), 1.0, "why", "m", source="paper 001 eq 39"),
                       comparison_row("no paper value", None, 3.0, "rovlab only")]
    if ctx.paper_vehicle:
        out.verdicts = [verdict_row("PD [best] | in z", 0.0652, 0.01, "reproduced", "ranking held",
                                    "paper 001 sec 8, Table 2"),
                        verdict_row("order 20", 20, 20, "partly", "same order", "paper 001 sec 7")]
    return out


def _refuted(ctx):
    return StageOutput({"y": 2.0}, verdicts=[verdict_row("MPC best", "MPC", "PID", "refuted", "PID lower",
                                                         "paper 000 Table 1")])


def _fake_stages(monkeypatch, p001=(), p000=()):
    monkeypatch.setattr(paper001, "STAGES", tuple(p001))
    monkeypatch.setattr(paper000, "STAGES", tuple(p000))


@pytest.fixture
def fake_report(tmp_path, monkeypatch):
    _fake_stages(monkeypatch, [Stage("table2", "Table 2 run", _judged), Stage("added_mass", "Added mass", _judged)],
                 [Stage("table1", "Table 1 run", _refuted)])
    out = tmp_path / "rep"
    return out, reproduce(out, quick=True)


def test_verdicts_go_to_results_json_with_paper_stage_and_section(fake_report):
    out, res = fake_report
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["verdicts"] == res["verdicts"]
    v = on_disk["verdicts"]
    assert [(x["paper"], x["stage"], x["section"], x["verdict"]) for x in v] == [
        ("paper001", "table2", "paper001-table2", "reproduced"), ("paper001", "table2", "paper001-table2", "partly"),
        ("paper001", "added_mass", "paper001-added-mass", "reproduced"),
        ("paper001", "added_mass", "paper001-added-mass", "partly"),
        ("paper000", "table1", "paper000-table1", "refuted")]
    assert set(v[0]) == {"paper", "stage", "claim", "paper_value", "rovlab_value", "verdict", "reason", "source",
                         "section"}  # results.json sorts its keys
    assert v[0]["paper_value"] == 0.0652 and v[0]["source"] == "paper 001 sec 8, Table 2"


def test_markdown_opens_with_the_verdicts_then_the_contents(fake_report):
    out, _ = fake_report
    md = (out / "REPRODUCTION.md").read_text()
    heads = [line for line in md.splitlines() if line.startswith("## ")]
    assert heads == ["## Verdicts", "## Contents", "## Paper 001", "## Paper 000"]
    assert "5 headline claims: 2 reproduced, 2 partly, 0 not reproduced, 1 refuted." in md
    # grouped by paper, each claim linked to its stage's anchor; '[', ']' and '|' escaped
    assert md.index("**Paper 001**") < md.index("**Paper 000**") < md.index("## Contents")
    assert ("| [PD \\[best\\] \\| in z](#paper001-table2) | 0.0652 | paper 001 sec 8, Table 2 | 0.01 | "
            "**reproduced** | ranking held |") in md
    assert "| [MPC best](#paper000-table1) | MPC | paper 000 Table 1 | PID | **refuted** | PID lower |" in md
    contents = md[md.index("## Contents"):md.index('<a id="paper001">')]
    assert re.findall(r"\]\(#([^)]+)\)", contents) == ["verdicts", "paper001", "paper001-table2",
                                                        "paper001-added-mass", "paper000", "paper000-table1"]
    # every link into the document has its anchor, and every anchor is there once
    anchors = re.findall(r'<a id="([^"]+)"></a>', md)
    assert len(anchors) == len(set(anchors))
    assert set(re.findall(r"\]\(#([^)]+)\)", md)) <= set(anchors)


def test_comparison_tables_have_the_source_after_the_paper(fake_report):
    out, _ = fake_report
    md = (out / "REPRODUCTION.md").read_text()
    assert "| quantity | paper | source | rovlab | difference | explanation |" in md
    assert "| gain \\| norm (m) | 2 | paper 001 eq 39 | 1 | -50.0 % | why |" in md
    assert "| no paper value | - | - | 3 | - | rovlab only |" in md
    page = (out / "index.html").read_text()
    assert ("<tr><th>quantity</th><th>paper</th><th>source</th><th>rovlab</th><th>difference</th>"
            "<th>explanation</th></tr>") in page
    assert "<td>2</td><td>paper 001 eq 39</td><td>1</td>" in page


def test_html_has_the_verdict_table_the_contents_and_the_section_ids(fake_report):
    out, _ = fake_report
    page = (out / "index.html").read_text()
    assert page.index("id='verdicts'") < page.index("id='verdict-table'") < page.index("id='contents'") \
        < page.index("<h2 id='paper001'>")
    for sid in ("paper001-table2", "paper001-added-mass", "paper000-table1"):
        assert f"<h3 id='{sid}'>" in page and f"href='#{sid}'" in page
    assert "<tr class='v-refuted'><td><a href='#paper000-table1'>MPC best</a></td>" in page
    assert "PD [best] | in z" in page  # no Markdown escapes in the HTML
    ids = re.findall(r"\bid='([^']+)'", page)
    assert len(ids) == len(set(ids))
    assert {h[1:] for h in re.findall(r"href='(#[^']*)'", page)} <= set(ids)


def test_without_verdicts_the_report_says_so_in_one_line(tmp_path, monkeypatch):
    from rovlab.vehicles.spec import shipped_vehicle_path

    def unjudged(ctx):
        return StageOutput({}, comparisons=[comparison_row("q", ctx.paper(1.0), 1.0, "why", source="paper 001 eq 39")])

    # the papers' vehicle, no stage judging: the line says no stage did
    _fake_stages(monkeypatch, [Stage("drag", "Drag", unjudged)])
    out = tmp_path / "rep"
    assert reproduce(out, quick=True)["verdicts"] == []
    md = (out / "REPRODUCTION.md").read_text()
    assert "No verdicts: no stage of this run judged a headline claim of the papers." in md
    assert "| claim |" not in md and "verdict-table" not in (out / "index.html").read_text()
    # another vehicle (whose stages give no verdicts): the line says why
    _fake_stages(monkeypatch, [Stage("table2", "Table 2 run", _judged)])
    other = tmp_path / "other"
    res = reproduce(other, quick=True, vehicle_path=shipped_vehicle_path("bluerov2_heavy"))
    assert res["paper_vehicle"] is False and res["verdicts"] == []
    for f in ("REPRODUCTION.md", "index.html"):
        assert "No verdicts: this vehicle is not the RRC ROV II the papers describe" in (other / f).read_text()


def test_a_verdict_outside_the_four_fails_its_stage(tmp_path, monkeypatch):
    def bad(ctx):
        return StageOutput({}, verdicts=[{"claim": "c", "paper_value": 1, "rovlab_value": 1, "verdict": "confirmed",
                                          "reason": "r", "source": "paper 001 Table 2"}])

    _fake_stages(monkeypatch, [Stage("bad", "Bad", bad), Stage("table2", "Table 2 run", _judged)])
    res = reproduce(tmp_path / "rep", quick=True)
    assert "verdict = 'confirmed'" in res["errors"]["paper001.bad"]
    assert [v["stage"] for v in res["verdicts"]] == ["table2", "table2"]


def test_section_ids_are_derived_from_paper_and_key_and_unique():
    st = [Stage("table2", "t", None), Stage("added_mass", "t", None), Stage("table2", "other title", None),
          Stage("", "t", None), Stage("Gain Sweeps!", "t", None)]
    plan = [("paper001", s) for s in st] + [("paper000", st[0])]
    ids = _section_ids(plan)
    assert ids == ["paper001-table2", "paper001-added-mass", "paper001-table2-2", "paper001-2",
                   "paper001-gain-sweeps", "paper000-table2"]
    assert _section_ids(plan) == ids


def test_the_real_stages_have_unique_ids_from_their_keys():
    plan = [("paper001", s) for s in paper001.STAGES] + [("paper000", s) for s in paper000.STAGES]
    ids = _section_ids(plan)
    assert len(set(ids)) == len(ids)
    assert ids == [f"{p}-{s.key.replace('_', '-')}" for p, s in plan]


# ------------------------------------------------------------------------------ the quick report
def test_every_markdown_table_row_has_its_headers_columns(quick_report):
    out, _ = quick_report
    width = None
    for line in (out / "REPRODUCTION.md").read_text().splitlines():
        if not line.startswith("|"):
            width = None
            continue
        n = len(SEP.findall(line))
        if width is None:
            width = n  # the header
        assert n == width, f"a '|' inside a cell is not escaped: {line}"


def test_the_quick_report_opens_with_verdicts_and_contents(quick_report):
    out, res = quick_report
    md = (out / "REPRODUCTION.md").read_text()
    heads = [line for line in md.splitlines() if line.startswith("## ")]
    assert heads[:2] == ["## Verdicts", "## Contents"] and heads[2:] == ["## Paper 001", "## Paper 000"]
    assert isinstance(res["verdicts"], list)
    for v in res["verdicts"]:
        assert f"](#{v['section']})" in md and f'<a id="{v["section"]}"></a>' in md

"""Every number of a paper that REPRODUCTION.md quotes says where the paper prints it.

The rule, checked on the comparison tables of a quick report (``quick_report``, RRC ROV II):

- a row quotes the paper when its ``paper`` cell is not ``-`` (``-``: the paper prints no
  number for it, or the vehicle is not the papers');
- such a row's ``source`` cell names a place in a paper: it starts with the paper ("paper 000"
  or "paper 001") and names a part of it by one of the words a referee would look under:
  sec (section), eq / eqs, Fig / Figs, Table, abstract, conclusion, or text (a sentence of the
  running text, best with the section: "paper 001 sec 8 text").  Several places are joined with
  "; " or ", " ("paper 001 sec 8, Table 2"); only the first has to start with the paper.

A failure lists every row without a source (section, quantity, the paper's value): the to-do
list of the stages in paper000.py / paper001.py.
"""

import re

import pytest

from rovlab.studies.stage import VERDICTS, comparison_row, verdict_row

#: a place in one of the two papers (see the module docstring)
SOURCE = re.compile(r"^paper 00[01]\b.*\b(sec|eqs?|Figs?|Table|abstract|conclusion|text)\b")
#: a cell separator: a '|' not escaped as '\|'
SEP = re.compile(r"(?<!\\)\|")


def _cells(line: str) -> list:
    return [c.strip().replace("\\|", "|") for c in SEP.split(line.strip())[1:-1]]


def comparison_rows(md: str):
    """(section, row dict) of every comparison-table row of a REPRODUCTION.md.

    A comparison table is one whose header starts with ``quantity``; the section is the
    ``### `` heading above it, prefixed by its paper's ``## `` heading.
    """
    paper = stage = ""
    header = None
    for line in md.splitlines():
        if line.startswith("## "):
            paper, header = line[3:].strip(), None
        elif line.startswith("### "):
            stage, header = line[4:].strip(), None
        elif line.startswith("|"):
            cells = _cells(line)
            if header is None:
                header = cells
            elif set(line) <= set("|- "):
                continue  # the | --- | line under the header
            elif header[0] == "quantity":
                yield f"{paper} / {stage}", dict(zip(header, cells))
        else:
            header = None


def test_the_parser_reads_a_comparison_table():
    md = "\n".join(["## Paper 001", "### Table 2", "",
                    "| quantity | paper | source | rovlab | difference | explanation |",
                    "| --- | --- | --- | --- | --- | --- |",
                    "| std z, PD (m) | 1.041 | paper 001 sec 8, Table 2 | 0.02 | -98.1 % | a \\| b |", "",
                    "| claim | paper | source | rovlab | verdict | reason |", "| --- | --- | --- | --- | --- | --- |",
                    "| x | 1 | paper 001 Table 2 | 1 | reproduced | y |"])
    rows = list(comparison_rows(md))
    assert rows == [("Paper 001 / Table 2", {"quantity": "std z, PD (m)", "paper": "1.041",
                                             "source": "paper 001 sec 8, Table 2", "rovlab": "0.02",
                                             "difference": "-98.1 %", "explanation": "a | b"})]


@pytest.mark.parametrize("source, ok", [
    ("paper 001 sec 8, Table 2", True), ("paper 000 Fig. 14", True), ("paper 001 eq 39", True),
    ("paper 001 eqs 40-42", True), ("paper 000 Figs 15-17", True), ("paper 000 abstract", True),
    ('paper 000 sec "Comparisons with different controllers", Table 1', True),
    ("paper 001 sec 8 text; paper 000 Table 1", True), ("paper 000 conclusion", True),
    ("", False), ("-", False), ("Table 2", False), ("paper 001", False), ("paper 002 Table 1", False),
    ("the paper's text", False), ("paper 0010 Table 2", False),
])
def test_the_source_rule(source, ok):
    assert bool(SOURCE.match(source)) is ok


def test_every_quoted_paper_value_names_its_source(quick_report):
    out, _ = quick_report
    rows = list(comparison_rows((out / "REPRODUCTION.md").read_text()))
    assert len(rows) > 50  # the parser found the report's tables
    missing = [f"{section}: {r['quantity']} (paper {r['paper']!r}, source {r.get('source', '')!r})"
               for section, r in rows if r["paper"] != "-" and not SOURCE.match(r.get("source", ""))]
    assert not missing, (f"{len(missing)} of the {sum(r['paper'] != '-' for _, r in rows)} paper values in "
                         "REPRODUCTION.md name no place in the paper (comparison_row(..., source=...)):\n"
                         + "\n".join(missing))


def test_every_verdict_names_its_source(quick_report):
    _, results = quick_report
    bad = [f"{v['paper']}.{v['stage']}: {v['claim']} (source {v['source']!r})"
           for v in results["verdicts"] if not SOURCE.match(v["source"])]
    assert not bad, "verdicts whose source names no place in a paper:\n" + "\n".join(bad)


# ------------------------------------------------------------------------------ the row builders
def test_comparison_row_keeps_its_source_and_the_difference():
    r = comparison_row("std z, PD", 1.0409, 0.5, "why", "m", source="paper 001 sec 8, Table 2")
    assert r == {"quantity": "std z, PD", "unit": "m", "paper": 1.0409, "source": "paper 001 sec 8, Table 2",
                 "rovlab": 0.5, "difference_percent": pytest.approx(100 * (0.5 - 1.0409) / 1.0409),
                 "explanation": "why"}
    # the old call (no source) still works: the source is empty, the report prints '-'
    old = comparison_row("order", "54", 54, "why")
    assert old["source"] == "" and old["difference_percent"] is None and old["unit"] == ""


@pytest.mark.parametrize("verdict", VERDICTS)
def test_verdict_row_takes_the_four_verdicts(verdict):
    v = verdict_row("PD-Hinf holds depth best", 0.0652, 0.01, verdict, "one line", "paper 001 sec 8, Table 2")
    assert v == {"claim": "PD-Hinf holds depth best", "paper_value": 0.0652, "rovlab_value": 0.01,
                 "verdict": verdict, "reason": "one line", "source": "paper 001 sec 8, Table 2"}


def test_the_four_verdicts_are_the_only_ones():
    assert VERDICTS == ("reproduced", "partly", "not reproduced", "refuted")


@pytest.mark.parametrize("verdict", ["Reproduced", "partial", "not_reproduced", "", None, "confirmed"])
def test_verdict_row_refuses_any_other_verdict(verdict):
    with pytest.raises(ValueError, match="choose one of 'reproduced', 'partly', 'not reproduced', 'refuted'"):
        verdict_row("claim", 1, 1, verdict, "reason", "paper 001 Table 2")


@pytest.mark.parametrize("claim, source", [("", "paper 001 Table 2"), ("claim", ""), ("claim", "  "),
                                           ("claim", None)])
def test_verdict_row_needs_its_claim_and_source(claim, source):
    with pytest.raises(ValueError, match="a verdict needs its claim and where the paper makes it"):
        verdict_row(claim, 1, 1, "reproduced", "reason", source)

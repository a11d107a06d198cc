"""`rovlab reproduce`: run the papers' studies and write the report folder.

DIR/index.html         the report (opens from disk, no server; figures as files beside it)
DIR/REPRODUCTION.md    every number of the paper beside rovlab's, where the paper prints it, the
                       difference and why
DIR/results.json       the numbers (same seed -> byte-identical file in one process; across
                       processes the PD-H-infinity numbers' last bits may differ, <= 2.4e-11
                       relative seen: the synthesis's rounding); "verdicts": the headline
                       claims, one dict each
DIR/timings.json       stage -> seconds (kept apart so results.json stays reproducible)
DIR/figures/*.png|pdf  DIR/tables/*.csv

The folder is built under a temporary name and moved into place only when every stage has
finished (`rovlab._io.atomic_directory`), so an interrupted run leaves nothing that looks
complete.

Both documents open with the verdict table (one row per headline claim a stage judged,
`rovlab.studies.stage.verdict_row`, grouped by paper, each linked to its stage's section) and a
table of contents; then one section per paper and per stage.  A section's id is derived from
the paper and the stage key (``paper001-table2``), so links into a report stay valid from one run
(and one version of the stage titles) to the next.
"""

from __future__ import annotations

import contextlib
import csv
import html
import re
import time
from pathlib import Path
from typing import Callable

import rovlab
from rovlab.errors import InputError, RovlabError
from rovlab._io import atomic_directory, atomic_write_json, check_output_directory
from rovlab._validate import figure_formats

PAPERS = {
    "paper001": "Chin, Lau, Low, Seet: Dynamic modelling and cascaded controller design of a "
                "low-speed maneuvering ROV (RRC ROV II)",
    "paper000": "Chin et al.: Decentralized model predictive control of the RRC ROV with design scaling",
    "sensitivity": "How each headline result moves as each value the papers lost or left open moves over "
                   "its plausible range (rovlab.studies.sensitivity, on the sweep engine)",
}
#: what ``--only`` may name: a group of stages, or ``all``; the default runs both papers
ONLY = ("paper000", "paper001", "sensitivity", "all")


#: ids the report gives its own sections; a stage's id is never one of them
_RESERVED_IDS = ("verdicts", "contents", *PAPERS)


def _paper_heading(paper: str) -> str:
    if paper == "sensitivity":
        return "Beyond the papers: which conclusions survive the reconstruction"
    return f"Paper {paper.removeprefix('paper')}"


def _section_ids(plan) -> list:
    """The HTML id / Markdown anchor of each (paper, stage) of ``plan``: ``paper001-table2``.

    Derived from the paper and the stage key only, not from the title, so an edited title keeps
    its links; lower case, runs of anything but letters and digits become one hyphen.  Both
    documents set the id explicitly (``<a id=...>`` before a Markdown heading) rather than rely
    on a renderer's heading slugs, which differ between renderers.  A clash (two stages of a
    paper with one key) gets -2, -3, ... in plan order, so ids stay unique and still the same
    from run to run.
    """
    ids: list = []
    for paper, st in plan:
        base = re.sub(r"[^a-z0-9]+", "-", f"{paper}-{st.key}".lower()).strip("-")
        sid, n = base, 2
        while sid in ids or sid in _RESERVED_IDS:
            sid, n = f"{base}-{n}", n + 1
        ids.append(sid)
    return ids


def _verdict_counts(verdicts) -> str:
    """The count line: 'N headline claims: N reproduced, N partly, N not reproduced, N refuted.'

    Every verdict is named, zeros too, so that a reader sees that none was refuted.
    """
    from rovlab.studies.stage import VERDICTS

    n = len(verdicts)
    counts = ", ".join(f"{sum(v['verdict'] == k for v in verdicts)} {k}" for k in VERDICTS)
    return f"{n} headline claim{'s' if n != 1 else ''}: {counts}."


def _no_verdicts(results) -> str:
    if not results.get("paper_vehicle"):
        return ("No verdicts: this vehicle is not the RRC ROV II the papers describe, so their claims are "
                "not judged on it.")
    return "No verdicts: no stage of this run judged a headline claim of the papers."


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _diff(r) -> str:
    d = r.get("difference_percent")
    return "-" if d is None else f"{d:+.1f} %"


def _clean(obj):
    """Non-finite floats -> strings, for JSON."""
    import math

    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        try:
            return _clean(obj.item())
        except (TypeError, ValueError):
            return obj
    return obj


def _write_csv(path: Path, rows: list) -> None:
    cols: list = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt_csv(r.get(k)) for k in cols})


def _fmt_csv(v):
    if isinstance(v, float):
        return repr(v)
    return "" if v is None else v


def reproduce(out, *, vehicle_path=None, quick: bool = False, only: str | None = None, seed: int = 0,
              progress: Callable[[int, int, str], None] | None = None, figures=("png", "pdf")) -> dict:
    """Run the studies and write the report folder ``out`` (see the module docstring).

    Parameters
    ----------
    out : path of the report folder (replaced only if rovlab wrote it)
    vehicle_path : vehicle file (default: the shipped RRC ROV II)
    quick : short horizons and coarse grids (CI)
    only : "paper000" | "paper001" | "sensitivity" (the reconstruction-sensitivity study, its own
        stage: minutes, not seconds) | "all" (the three) | None (both papers)
    seed : seed of the measurement noise in the simulation studies
    progress : ``progress(done, total, stage_title)`` called before each stage and at the end
    figures : the figures' file formats, any of "png", "pdf" (a sequence or "png,pdf"); () or
        "none" draws none (the numbers, tables and documents only; results.json is the same
        either way; `rovlab._validate.figure_formats`)

    Returns
    -------
    dict : the content of results.json
    """
    from rovlab.model.vehicle import Vehicle
    from rovlab.studies import paper000, paper001, sensitivity
    from rovlab.studies.parameters import is_paper_vehicle
    from rovlab.plot.background import BackgroundFigures
    from rovlab.studies.stage import StudyContext

    if only not in (None, *ONLY):
        raise InputError(f"only = {only!r}; choose one of {', '.join(ONLY)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed = {seed!r} must be a whole number >= 0")
    figures = figure_formats(figures or ())
    check_output_directory(out)
    vehicle = Vehicle.from_file(vehicle_path)
    groups = (("paper001", paper001), ("paper000", paper000), ("sensitivity", sensitivity))
    chosen = {None: ("paper001", "paper000"), "all": tuple(g for g, _ in groups)}.get(only, (only,))
    plan = [(paper, st) for paper, mod in groups if paper in chosen for st in mod.STAGES]
    total = len(plan)
    paper_vehicle = is_paper_vehicle(vehicle)
    results = {"rovlab_version": rovlab.__version__, "vehicle": vehicle.name,
               "vehicle_sha256": vehicle.sha256, "vehicle_source": vehicle.source, "paper_vehicle": paper_vehicle,
               "controlled_dofs": list(vehicle.channels.pose_names), "seed": seed, "quick": bool(quick)}
    timings: dict = {}
    errors: dict = {}
    sections = []
    verdicts: list = []
    section_ids = _section_ids(plan)
    with atomic_directory(out) as tmp:
        figs = tmp / "figures"
        tables = tmp / "tables"
        if figures:
            figs.mkdir()
        tables.mkdir()
        ctx = StudyContext(vehicle=vehicle, figures=figs, quick=quick, seed=seed, paper_vehicle=paper_vehicle,
                           figure_formats=figures)
        # figures are saved by a second process while the next stage computes (rovlab.plot.background)
        # the stages' batched simulations leave the second core to the figure process; with no
        # figures to save they take both
        with BackgroundFigures() as background, (_one_numba_thread() if figures else contextlib.nullcontext()):
            _run_stages(plan, section_ids, ctx, progress, background, results, timings, errors, sections, verdicts,
                        tables)
            for label, stem, msg in background.wait():
                errors[label] = f"{errors[label]}; {msg}" if label in errors else msg
                for paper, st, so, _ in sections:
                    if f"{paper}.{st.key}" == label:
                        # a stage lists a figure of a subfolder as "coupling_paper001/STEM"
                        so.figures = [f for f in so.figures if f[0].rsplit("/", 1)[-1] != stem]
                        so.text += f"\n\n**Figure failed**: {msg}"
        results["verdicts"] = verdicts
        if errors:
            results["errors"] = errors
        if progress:
            progress(total, total, "writing the report")
        results = _clean(results)
        atomic_write_json(tmp / "results.json", results)
        atomic_write_json(tmp / "timings.json", {k: round(v, 3) for k, v in timings.items()}
                          | {"total": round(sum(timings.values()), 3)})
        (tmp / "REPRODUCTION.md").write_text(_markdown(results, sections, quick, figures))
        (tmp / "index.html").write_text(_html(results, sections, quick, figures))
    return results


@contextlib.contextmanager
def _one_numba_thread():
    """The batched simulations of the stages on one thread: the other core saves the figures.
    A parallel loop sharing a core with the figure process runs at the pace of its slower thread
    (static chunks), so two threads would take both cores' time for one core's work."""
    import numba

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(threads)


def _run_stages(plan, section_ids, ctx, progress, background, results, timings, errors, sections, verdicts, tables):
    """Run each stage of ``plan`` into the report's collections (a stage that fails is reported
    in ``errors`` and its section; the others still run)."""
    from rovlab.studies.stage import StageOutput, verdict_row

    total = len(plan)
    for i, ((paper, st), sid) in enumerate(zip(plan, section_ids)):
        if progress:
            progress(i, total, f"{paper}: {st.title}")
        background.label = f"{paper}.{st.key}"
        t0 = time.perf_counter()
        try:
            so = st.run(ctx)
            # checked again here: a hand-made dict with a verdict outside the four (or no
            # source) fails its stage visibly rather than printing as if it were one
            found = [{"paper": paper, "stage": st.key,
                      **verdict_row(v["claim"], v["paper_value"], v["rovlab_value"], v["verdict"],
                                    v["reason"], v["source"]),
                      "section": sid} for v in so.verdicts]
        except Exception as exc:  # noqa: BLE001 - Ctrl-C / SIGTERM (BaseException) still abort
            # one stage that cannot be done for this vehicle (a design condition fails, a
            # library refuses its numbers) is reported, and the others still run
            msg = str(exc) if isinstance(exc, RovlabError) else f"{type(exc).__name__}: {exc}"
            so = StageOutput({}, text=f"**Stage failed**: {msg}")
            errors[f"{paper}.{st.key}"] = msg
            found = []
        verdicts += found
        timings[f"{paper}.{st.key}"] = time.perf_counter() - t0
        # the sensitivity study's results are top-level (results.json reconstruction_sensitivity)
        (results if paper == "sensitivity" else results.setdefault(paper, {})).update(so.results)
        for name, rows in so.tables.items():
            if rows:
                _write_csv(tables / f"{name}.csv", rows)
        sections.append((paper, st, so, sid))


# ------------------------------------------------------------------------------ REPRODUCTION.md
def _markdown(results, sections, quick, figures=("png", "pdf")) -> str:
    L = [f"# Reproduction report (rovlab {results['rovlab_version']})", "",
         f"Vehicle: **{results['vehicle']}** (sha256 {results['vehicle_sha256'][:12]}...), seed "
         f"{results['seed']}{', QUICK mode: short horizons and coarse grids' if quick else ''}.", "",
         ("Every row puts a number the paper prints beside rovlab's, with the difference and its "
          "explanation.  `-` means the paper gives no number (shown only graphically or lost in "
          "the extraction)." if results.get("paper_vehicle") else
          "This vehicle is not the RRC ROV II the papers describe, so the paper column is empty: each row "
          "gives rovlab's number for this vehicle and how it came about; the studies use the papers' "
          "controller structures with gains from rovlab's design rules."), ""]
    if results.get("errors"):
        L += ["**Stages that failed:** " + "; ".join(f"{k}: {v}" for k, v in results["errors"].items()), ""]
    L += _markdown_verdicts(results) + _markdown_contents(sections)
    current = None
    for paper, st, so, sid in sections:
        if paper != current:
            current = paper
            L += [_md_anchor(paper), "", f"## {_paper_heading(paper)}", "", f"*{PAPERS[paper]}*", ""]
        L += [_md_anchor(sid), "", f"### {st.title}", ""]
        if so.text:
            L += [so.text, ""]
        if so.comparisons:
            L += ["| quantity | paper | source | rovlab | difference | explanation |",
                  "| --- | --- | --- | --- | --- | --- |"]
            for r in so.comparisons:
                unit = f" ({r['unit']})" if r.get("unit") else ""
                L.append(_md_row((f"{r['quantity']}{unit}", _fmt(r["paper"]), r.get("source") or "-",
                                  _fmt(r["rovlab"]), _diff(r), r["explanation"])))
            L.append("")
        for stem, cap in so.figures:
            L.append(f"- figure: [{cap}](figures/{stem}.{(figures or ('png',))[0]})")
        for name, rows in so.tables.items():
            if rows:  # an empty table writes no CSV (see reproduce), so it gets no link either
                L.append(f"- table: [tables/{name}.csv](tables/{name}.csv)")
        L.append("")
    return "\n".join(L)


def _md_anchor(sid: str) -> str:
    # an explicit anchor: the same id as index.html, whatever a renderer's heading slugs are
    return f'<a id="{sid}"></a>'


def _md_row(cells) -> str:
    # a '|' inside a cell (norms, |G|, block lists) would split the row, a line break end it
    return "| " + " | ".join(str(c).replace("|", "\\|").replace("\n", " ") for c in cells) + " |"


def _md_link(text: str, sid: str) -> str:
    return "[" + re.sub(r"([\[\]])", r"\\\1", str(text)) + f"](#{sid})"


def _grouped(verdicts):
    """The verdicts by paper, in the report's order of the papers."""
    order = list(dict.fromkeys(v["paper"] for v in verdicts))
    return [(p, [v for v in verdicts if v["paper"] == p]) for p in order]


def _markdown_verdicts(results) -> list:
    L = [_md_anchor("verdicts"), "", "## Verdicts", ""]
    verdicts = results.get("verdicts") or []
    if not verdicts:
        return L + [_no_verdicts(results), ""]
    L += [_verdict_counts(verdicts), ""]
    for paper, rows in _grouped(verdicts):
        L += [f"**{_paper_heading(paper)}** ({_verdict_counts(rows)[:-1]})", "",
              "| claim | paper | source | rovlab | verdict | reason |", "| --- | --- | --- | --- | --- | --- |"]
        L += [_md_row((_md_link(v["claim"], v["section"]), _fmt(v["paper_value"]), v["source"],
                       _fmt(v["rovlab_value"]), f"**{v['verdict']}**", v["reason"])) for v in rows]
        L.append("")
    return L


def _markdown_contents(sections) -> list:
    L = [_md_anchor("contents"), "", "## Contents", "", f"- {_md_link('Verdicts', 'verdicts')}"]
    current = None
    for paper, st, _so, sid in sections:
        if paper != current:
            current = paper
            L.append(f"- {_md_link(_paper_heading(paper), paper)}: *{PAPERS[paper]}*")
        L.append(f"  - {_md_link(st.title, sid)}")
    return L + [""]


# ------------------------------------------------------------------------------ index.html
_CSS = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
        "table{border-collapse:collapse;margin:1em 0;font-size:90%}td,th{border:1px solid #ccc;"
        "padding:3px 6px;vertical-align:top}th{background:#f0f0f0}img{max-width:100%;border:1px solid #ddd}"
        "figure{margin:1em 0}figcaption{font-size:90%;color:#555}"
        "tr.v-reproduced td.verdict{background:#e3f2e3}tr.v-partly td.verdict{background:#fbf1d0}"
        "tr.v-not-reproduced td.verdict{background:#f6dede}tr.v-refuted td.verdict{background:#eab9b9}"
        "nav ul{margin:0.3em 0}")


def _html(results, sections, quick, figures=("png", "pdf")) -> str:
    e = html.escape
    H = ["<!DOCTYPE html>", "<html><head><meta charset='utf-8'>",
         f"<title>rovlab reproduction: {e(results['vehicle'])}</title><style>{_CSS}</style></head><body>",
         f"<h1>Reproduction report: {e(results['vehicle'])}</h1>",
         f"<p>rovlab {e(results['rovlab_version'])}, seed {results['seed']}"
         f"{' (quick mode)' if quick else ''}.  Numbers: <a href='results.json'>results.json</a>; "
         "paper beside rovlab: <a href='REPRODUCTION.md'>REPRODUCTION.md</a>; tables in "
         "<code>tables/</code>.</p>"]
    if results.get("errors"):
        H.append("<p><b>Stages that failed:</b> " + e("; ".join(f"{k}: {v}" for k, v in results["errors"].items()))
                 + "</p>")
    H += _html_verdicts(results) + _html_contents(sections)
    current = None
    for paper, st, so, sid in sections:
        if paper != current:
            current = paper
            H += [f"<h2 id='{paper}'>{_paper_heading(paper)}</h2>", f"<p><i>{e(PAPERS[paper])}</i></p>"]
        H.append(f"<h3 id='{sid}'>{e(st.title)}</h3>")
        if so.text:
            H.append(f"<p>{e(so.text)}</p>")
        if so.comparisons:
            H.append("<table class='comparison'><tr><th>quantity</th><th>paper</th><th>source</th><th>rovlab</th>"
                     "<th>difference</th><th>explanation</th></tr>")
            for r in so.comparisons:
                unit = f" ({r['unit']})" if r.get("unit") else ""
                H.append(f"<tr><td>{e(r['quantity'] + unit)}</td><td>{e(_fmt(r['paper']))}</td>"
                         f"<td>{e(r.get('source') or '-')}</td><td>{e(_fmt(r['rovlab']))}</td><td>{e(_diff(r))}</td>"
                         f"<td>{e(r['explanation'])}</td></tr>")
            H.append("</table>")
        for stem, cap in so.figures:
            pdf = f" (<a href='figures/{e(stem)}.pdf'>PDF</a>)" if "pdf" in figures else ""
            if "png" in figures:
                H.append(f"<figure><img src='figures/{e(stem)}.png' alt='{e(cap)}'>"
                         f"<figcaption>{e(cap)}{pdf}</figcaption></figure>")
            else:  # a PDF cannot be shown inline: linked
                H.append(f"<p>Figure: <a href='figures/{e(stem)}.pdf'>{e(cap)}</a></p>")
        written = [n for n, rows in so.tables.items() if rows]  # an empty table writes no CSV
        if written:
            H.append("<p>Tables: " + ", ".join(f"<a href='tables/{e(n)}.csv'>{e(n)}.csv</a>" for n in written)
                     + "</p>")
    H.append("</body></html>")
    return "\n".join(H) + "\n"


def _html_verdicts(results) -> list:
    e = html.escape
    H = ["<h2 id='verdicts'>Verdicts</h2>"]
    verdicts = results.get("verdicts") or []
    if not verdicts:
        return H + [f"<p id='verdict-counts'>{e(_no_verdicts(results))}</p>"]
    H += [f"<p id='verdict-counts'>{e(_verdict_counts(verdicts))}</p>",
          "<table id='verdict-table'><tr><th>claim</th><th>paper</th><th>source</th><th>rovlab</th>"
          "<th>verdict</th><th>reason</th></tr>"]
    for paper, rows in _grouped(verdicts):
        H.append(f"<tr><th colspan='6'><a href='#{paper}'>{_paper_heading(paper)}</a>: "
                 f"{e(_verdict_counts(rows))}</th></tr>")
        for v in rows:
            H.append(f"<tr class='v-{v['verdict'].replace(' ', '-')}'>"
                     f"<td><a href='#{v['section']}'>{e(v['claim'])}</a></td><td>{e(_fmt(v['paper_value']))}</td>"
                     f"<td>{e(v['source'])}</td><td>{e(_fmt(v['rovlab_value']))}</td>"
                     f"<td class='verdict'>{e(v['verdict'])}</td><td>{e(v['reason'])}</td></tr>")
    return H + ["</table>"]


def _html_contents(sections) -> list:
    e = html.escape
    H = ["<nav id='contents'><h2>Contents</h2><ul>", "<li><a href='#verdicts'>Verdicts</a></li>"]
    current = None
    for paper, st, _so, sid in sections:
        if paper != current:
            if current is not None:
                H.append("</ul></li>")
            current = paper
            H.append(f"<li><a href='#{paper}'>{_paper_heading(paper)}</a>: <i>{e(PAPERS[paper])}</i><ul>")
        H.append(f"<li><a href='#{sid}'>{e(st.title)}</a></li>")
    if current is not None:
        H.append("</ul></li>")
    return H + ["</ul></nav>"]

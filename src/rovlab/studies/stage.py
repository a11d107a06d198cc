"""The stage mechanism of the paper studies: what a stage gets and what it returns.

A stage is ``run(ctx: StudyContext) -> StageOutput``; `rovlab.studies.reproduce` runs the
`STAGES` of `rovlab.studies.paper001` and `rovlab.studies.paper000` and writes what they return
(results.json entries, CSV tables, figures, the paper-vs-rovlab comparison rows and the
verdicts on the papers' headline claims).

Every number of a paper that a stage quotes says where the paper prints it (``source``: "paper
001 sec 8, Table 2", "paper 000 Fig. 14", "paper 001 eq 39"), so a referee can check the quote
without searching the paper.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

__all__ = ["StudyContext", "StageOutput", "Stage", "VERDICTS", "comparison_row", "verdict_row",
           "stage_figure"]


@dataclass
class StudyContext:
    """What every stage gets: the vehicle, where figures go, quick mode and the seed.

    ``paper_vehicle`` says whether the vehicle is the one the papers describe (the shipped RRC
    ROV II, `rovlab.studies.parameters.is_paper_vehicle`): only then do the papers' printed
    numbers appear beside rovlab's (`paper`), and the studies use the RRC ROV II study's values.
    """

    vehicle: object
    figures: Path
    quick: bool = False
    seed: int = 0
    paper_vehicle: bool = False
    #: the file formats of every figure; () draws none (`rovlab reproduce --figures none`)
    figure_formats: tuple = ("png", "pdf")

    def paper(self, value):
        """A number the paper prints: itself for the papers' vehicle, None for any other."""
        return value if self.paper_vehicle else None


@dataclass
class StageOutput:
    """What a stage returns; `rovlab.studies.reproduce` writes each part.

    Attributes
    ----------
    results : dict
        JSON-ready numbers, merged into results.json under the stage's paper.
    tables : dict
        name -> list of row dicts, written as tables/NAME.csv (an empty list writes nothing).
    figures : list
        (stem, caption) of the figures the stage saved with `stage_figure`.
    comparisons : list
        `comparison_row` dicts: every number the paper prints beside rovlab's.
    verdicts : list
        `verdict_row` dicts: the stage's headline claims of the paper and whether rovlab
        reproduces them.  Given only for the papers' vehicle (``ctx.paper_vehicle``): on another
        vehicle the papers claim nothing.
    text : str
        A paragraph printed under the stage's heading (Markdown).
    """

    results: dict
    tables: dict = field(default_factory=dict)
    figures: list = field(default_factory=list)
    comparisons: list = field(default_factory=list)
    verdicts: list = field(default_factory=list)
    text: str = ""


def stage_figure(ctx, draw, stem, caption, out: StageOutput):
    """Draw the figure ``draw()`` returns, save it as figures/STEM.png and .pdf
    (`StudyContext.figure_formats`) and list it, with its caption, in ``out``.

    ``draw`` is called only when the run saves figures: with ``--figures none`` no figure is
    built at all (building one costs as much as a small stage: matplotlib's axes and ticks)."""
    if not ctx.figure_formats:
        return
    from rovlab.plot import save_figure

    save_figure(draw(), ctx.figures, stem, ctx.figure_formats)
    out.figures.append((stem, caption))


def _pct(a, b):
    return None if b in (0, None) or a is None else 100.0 * (a - b) / b


def comparison_row(quantity, paper, rovlab, explanation, unit="", source=""):
    """One row of REPRODUCTION.md: the paper's value beside rovlab's, the difference and why.

    Parameters
    ----------
    quantity : str
        What is compared ("std z, PD-Hinf").
    paper : number, str or None
        The value the paper prints; None where it prints none (or the vehicle is not the
        papers', `StudyContext.paper`).
    rovlab : number, str or None
        rovlab's value.
    explanation : str
        Why the two differ (or agree), built from what rovlab computed.
    unit : str, optional
        Unit of both values.
    source : str, optional
        Where the paper prints ``paper``: "paper 001 sec 8, Table 2", "paper 000 Fig. 14",
        "paper 001 eq 39".  Empty only for a row with no paper value; the report's tests ask
        for one on every other row.

    Returns
    -------
    dict
        quantity, unit, paper, source, rovlab, difference_percent (per cent of the paper's
        value, when both are numbers; else None), explanation.
    """
    diff = _pct(rovlab, paper) if isinstance(paper, (int, float)) and isinstance(rovlab, (int, float)) else None
    return {"quantity": quantity, "unit": unit, "paper": paper, "source": source, "rovlab": rovlab,
            "difference_percent": diff, "explanation": explanation}


#: the only verdicts on a paper's claim, strongest first: "partly" reproduces a part of the claim
#: (a ranking in some DOFs, a pattern without its numbers); "not reproduced" finds no support for
#: it at this run's fidelity; "refuted" finds evidence against it
VERDICTS = ("reproduced", "partly", "not reproduced", "refuted")


def verdict_row(claim, paper, rovlab, verdict, reason, source):
    """One headline claim of a paper, rovlab's finding and the verdict (the report's first table).

    Parameters
    ----------
    claim : str
        The claim in a few words ("PD-Hinf holds depth best (Table 2)").
    paper : number, str or None
        The paper's value of the claim.
    rovlab : number, str or None
        rovlab's value.
    verdict : str
        One of `VERDICTS`.
    reason : str
        One line: why this verdict.
    source : str
        Where the paper makes the claim ("paper 001 sec 8, Table 2").

    Returns
    -------
    dict
        claim, paper_value, rovlab_value, verdict, reason, source (``paper_value`` and
        ``rovlab_value`` so that results.json can put the paper's name under ``paper`` beside them).

    Raises
    ------
    ValueError
        A verdict outside `VERDICTS`, or an empty claim or source: a verdict a referee cannot
        trace to the paper is not one.
    """
    if verdict not in VERDICTS:
        raise ValueError(f"verdict = {verdict!r} for {claim!r}; choose one of {', '.join(map(repr, VERDICTS))}")
    for name, value in (("claim", claim), ("source", source)):
        if not isinstance(value, str) or not value.strip():
            raise ValueError(f"{name} = {value!r} in the verdict on {claim!r}: a verdict needs its claim and "
                             "where the paper makes it")
    return {"claim": claim, "paper_value": paper, "rovlab_value": rovlab, "verdict": verdict,
            "reason": reason, "source": source}


@dataclass(frozen=True)
class Stage:
    key: str
    title: str
    run: Callable[[StudyContext], StageOutput]

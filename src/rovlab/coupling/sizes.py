"""What a coupling analysis holds in memory, estimated from its options before it runs.

`rovlab.coupling.analysis.analyze_vehicle` evaluates the plant on a frequency grid and keeps,
per frequency, the complex response and the measures computed from it (Gershgorin bands,
dominance, RGA, condition numbers, the scaled responses of each scaling) and their JSON form.
Measured on the shipped vehicles (tracemalloc, 5 000 and 20 000 points, 4 x 4 and 6 x 6
plants) that is 6-10 complex arrays of the response's size at the peak; `ANALYSIS_FACTOR` rounds
it up.  `check_analysis_size` refuses a grid whose estimate exceeds the memory available, naming
the estimate and the option to change, before anything is allocated; ``rovlab analyze`` calls it
on its options and `analyze_vehicle` on the plant and the grid it is given.
"""

from __future__ import annotations

from dataclasses import dataclass

from rovlab._validate import check_memory
from rovlab.errors import InputError

#: the peak memory of an analysis in multiples of its frequency response (module docstring)
ANALYSIS_FACTOR = 12
#: bytes per complex entry
COMPLEX_BYTES = 16


@dataclass(frozen=True)
class AnalysisSize:
    """The frequency response's size and the analysis's estimated peak memory (bytes)."""

    n_omega: int
    n_outputs: int
    n_inputs: int
    response_bytes: int
    peak_bytes: int


def analysis_size(n_omega: int, n_outputs: int, n_inputs: int) -> AnalysisSize:
    """`AnalysisSize` of an analysis on ``n_omega`` frequencies of an ``n_outputs`` x
    ``n_inputs`` plant: frequencies x outputs x inputs x 16 bytes, times `ANALYSIS_FACTOR`."""
    for name, v in (("n_omega", n_omega), ("n_outputs", n_outputs), ("n_inputs", n_inputs)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InputError(f"analysis_size: {name} = {v!r} must be a whole number >= 1")
    resp = n_omega * n_outputs * n_inputs * COMPLEX_BYTES
    return AnalysisSize(n_omega, n_outputs, n_inputs, resp, ANALYSIS_FACTOR * resp)


def check_analysis_size(n_omega: int, n_outputs: int, n_inputs: int, *,
                        available: int | None = None, option: str = "--n-omega") -> AnalysisSize:
    """Refuse an analysis whose estimated memory (`analysis_size`) exceeds
    `rovlab._validate.MEMORY_SHARE` of the memory available (or of ``available`` bytes).

    Parameters
    ----------
    n_omega, n_outputs, n_inputs : int
        Grid points and the plant's size.
    available : int, optional
        Bytes to plan against (default: the memory available here).
    option : str
        What the advice names to change (``--n-omega`` on the command line; the ``omega`` grid
        of `rovlab.coupling.analysis.analyze_vehicle`).

    Returns
    -------
    AnalysisSize

    Raises
    ------
    InputError
        The estimate, and the grid size that would fit (``option``).
    """
    size = analysis_size(n_omega, n_outputs, n_inputs)
    from rovlab._validate import MEMORY_SHARE, available_memory

    avail = available_memory() if available is None else int(available)
    fit = ""
    if avail is not None:
        most = int(MEMORY_SHARE * avail // (ANALYSIS_FACTOR * n_outputs * n_inputs * COMPLEX_BYTES))
        if most >= 2:
            fit = f": {most:,} or fewer fit here"
    check_memory(size.peak_bytes,
                 f"the coupling analysis on {n_omega:,} frequencies of a {n_outputs} x {n_inputs} plant "
                 f"({n_omega:,} x {n_outputs} x {n_inputs} x {COMPLEX_BYTES} bytes, x {ANALYSIS_FACTOR} for the "
                 "measures computed from it)",
                 f"use fewer grid points ({option}{fit})", available=avail)
    return size

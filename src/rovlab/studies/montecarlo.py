"""The report of a Monte Carlo campaign: the distribution of every metric over the drawn cases.

A campaign is a sweep whose cases are drawn (`rovlab.studies.sweep.spec`, ``[monte_carlo]``:
distributions over design parameters, scenario fields and the vehicle's parametric uncertainty),
run by the sweep engine (batched on the compiled closed loop where the controller allows it).
This module turns its case records into what someone running a robustness campaign asks:

* ``failure_rate``: the share of cases that failed (the run raised: diverged, an impossible
  design) or did not meet the documented stability criterion (`rovlab.metrics.performance`),
  with the count of each reason;
* ``quantiles`` of every metric over the cases that ran (5, 25, 50, 75, 95 %);
* ``worst``: per metric the case with the largest value, with its drawn parameters;
* ``sensitivity``: Spearman's rank correlation of every metric, and of the failure indicator,
  with every drawn parameter (a monotone dependence, whatever its shape; Saltelli et al.,
  *Global Sensitivity Analysis: The Primer*, Wiley 2008, sec 1.2.4 on rank correlation as a
  sampling-based sensitivity measure), with the p-value of scipy;
* the cases as one labelled `xarray.Dataset` (dimension ``case``: the drawn parameters and the
  metrics), and figures (histograms, the sensitivity matrix, failures against the two parameters
  they depend on most).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CAMPAIGN_METRICS", "campaign_columns", "campaign_report", "campaign_dataset", "campaign_figures"]

#: the metrics a campaign reports: name -> (how to read it from a case's metrics, unit)
CAMPAIGN_METRICS = {
    "two_norm_total": (lambda m: m.get("two_norm_total"), "(m/s) s^0.5"),
    "final_position_error": (lambda m: m.get("final_position_error"), "m"),
    "position_spread": (lambda m: _norm3(m.get("std_pose")), "m"),
    "max_abs_thrust": (lambda m: m.get("max_abs_thrust"), "N"),
    "saturated_fraction": (lambda m: (m.get("verdict") or {}).get("saturated_fraction"), ""),
    "tilt_max_deg": (lambda m: (m.get("verdict") or {}).get("tilt_max_deg"), "deg"),
}
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def _norm3(std) -> float | None:
    if not isinstance(std, dict) or any(std.get(a) is None for a in "xyz"):
        return None
    return float(math.sqrt(sum(float(std[a]) ** 2 for a in "xyz")))


def _number(v) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else np.nan


def _reason(rec: dict) -> str | None:
    """Why a case failed, in a word, or None when it held."""
    if rec.get("status") != "ok":
        err = rec.get("error") or {}
        return "diverged" if err.get("type") == "SimulationDiverged" else f"failed ({err.get('type', 'error')})"
    m = rec.get("metrics") or {}
    if m.get("stable"):
        return None
    summary = (m.get("verdict") or {}).get("summary", "")
    return "cannot hold" if summary.startswith("cannot hold") else "not stable"


def campaign_columns(records: list, drawn: list) -> tuple[dict, dict, np.ndarray, list]:
    """What the report, the dataset and the figures read from the records, as columns:
    ``(P, M, failed, reasons)``: the drawn parameters and the `CAMPAIGN_METRICS` (name -> array
    over the cases, NaN where absent), whether each case failed, and why (`_reason`).  Computed
    once and passed as ``columns=`` to the three (the figures then need no records at all)."""
    P = {k: np.array([_number(r.get("params", {}).get(k)) for r in records]) for k in drawn}
    M = {name: np.array([_number(get(r.get("metrics") or {})) if r.get("status") == "ok" else np.nan
                         for r in records]) for name, (get, _) in CAMPAIGN_METRICS.items()}
    reasons = [_reason(r) for r in records]
    failed = np.array([x is not None for x in reasons])
    return P, M, failed, reasons


def campaign_report(records: list, drawn: list, *, columns=None) -> dict:
    """The campaign's report (module docstring) from its case records (``cases/*.json``) and the
    names of the drawn parameters (``[monte_carlo]`` keys); ``columns``: their
    `campaign_columns`, if computed already."""
    from scipy.stats import spearmanr

    n = len(records)
    P, M, failed, reasons = columns or campaign_columns(records, drawn)
    counts: dict = {}
    for x in reasons:
        if x is not None:
            counts[x] = counts.get(x, 0) + 1
    quant, worst = {}, {}
    for name, a in M.items():
        ok = np.isfinite(a)
        if not ok.any():
            continue
        quant[name] = {f"q{int(100 * q):02d}": float(np.quantile(a[ok], q)) for q in QUANTILES}
        quant[name]["mean"] = float(a[ok].mean())
        k = int(np.nanargmax(a))
        worst[name] = {"case_id": records[k]["case_id"], "value": float(a[k]),
                       "params": {p: records[k].get("params", {}).get(p) for p in drawn}}
    sens: dict = {}
    for name, a in {**M, "failed": failed.astype(float)}.items():
        row = {}
        for p, x in P.items():
            ok = np.isfinite(a) & np.isfinite(x)
            # a constant column has no rank correlation (scipy warns and returns NaN)
            if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(a[ok]) == 0:
                row[p] = {"rho": None, "p_value": None}
                continue
            rho, pv = spearmanr(x[ok], a[ok])
            row[p] = {"rho": float(rho), "p_value": float(pv)}
        sens[name] = row
    worst_failed = None
    if failed.any():
        # the failed case farthest from holding: the largest final error among those that ran,
        # else the first that raised
        fe = np.where(failed, M["final_position_error"], np.nan)
        k = int(np.nanargmax(fe)) if np.isfinite(fe).any() else int(np.flatnonzero(failed)[0])
        worst_failed = {"case_id": records[k]["case_id"], "reason": reasons[k],
                        "final_position_error": None if not np.isfinite(fe[k]) else float(fe[k]),
                        "params": {p: records[k].get("params", {}).get(p) for p in drawn}}
    return {"cases": n, "failed": int(failed.sum()), "failure_rate": float(failed.mean()) if n else 0.0,
            "failure_reasons": counts, "quantiles": quant, "worst": worst, "worst_failure": worst_failed,
            "sensitivity": sens, "drawn": list(drawn),
            "units": {k: u for k, (_, u) in CAMPAIGN_METRICS.items()},
            "method": "Spearman rank correlation of each metric (and of the failure indicator) with each drawn "
                      "parameter; quantiles over the cases that ran"}


def campaign_dataset(records: list | None, drawn: list, *, columns=None, case_ids=None):
    """The cases as an `xarray.Dataset`: dimension ``case`` (the case ids), a variable per drawn
    parameter (``param_<name>``) and per metric, ``failed`` and ``reason`` (``columns``: as
    `campaign_report`; with ``columns`` and ``case_ids``, ``records`` may be None)."""
    import xarray as xr

    P, M, failed, reasons = columns or campaign_columns(records, drawn)
    ids = case_ids if case_ids is not None else [r["case_id"] for r in records]
    coords = {"case": ("case", np.array(ids, dtype=str))}
    data = {f"param_{k}": ("case", v) for k, v in P.items()}
    data.update({k: ("case", v, {"units": CAMPAIGN_METRICS[k][1]}) for k, v in M.items()})
    data["failed"] = ("case", failed)
    data["reason"] = ("case", np.array([x or "" for x in reasons], dtype=str))
    return xr.Dataset(data, coords=coords, attrs={"drawn": ", ".join(drawn)})


def campaign_figures(report: dict, records: list | None, drawn: list, *, columns=None) -> dict:
    """{name: Figure}: histograms of the metrics with their quantiles, the sensitivity matrix,
    and the cases against the two drawn parameters the failures depend on most (``columns``: as
    `campaign_report`; given, ``records`` may be None)."""
    from rovlab.plot._figure import subplots

    P, M, failed, _ = columns or campaign_columns(records, drawn)
    figs = {}
    names = [k for k in CAMPAIGN_METRICS if k in report["quantiles"]]
    if names:
        cols = min(3, len(names))
        rows = -(-len(names) // cols)
        fig, axes = subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
        for ax, k in zip(axes.ravel(), names):
            a = M[k][np.isfinite(M[k])]
            ax.hist(a, bins=min(50, max(5, int(np.sqrt(a.size)))), color="0.55")
            q = report["quantiles"][k]
            for tag, ls in (("q05", ":"), ("q50", "-"), ("q95", ":")):
                ax.axvline(q[tag], color="C3", ls=ls, lw=1)
            unit = CAMPAIGN_METRICS[k][1]
            ax.set_xlabel(f"{k} ({unit})" if unit else k, fontsize=8)
            ax.set_ylabel("cases", fontsize=8)
            ax.grid(alpha=0.3)
        for ax in axes.ravel()[len(names):]:
            ax.set_visible(False)
        fig.suptitle(f"{report['cases']} cases, failure rate {100 * report['failure_rate']:.1f} % "
                     "(red: 5, 50, 95 % quantiles)", fontsize=9)
        fig.set_layout_engine("tight")  # applied when the figure is drawn
        figs["campaign_metrics"] = fig
    if drawn:
        rows_ = list(report["sensitivity"])
        S = np.array([[np.nan if report["sensitivity"][m][p]["rho"] is None else report["sensitivity"][m][p]["rho"]
                       for p in drawn] for m in rows_])
        fig, ax = subplots(1, 1, figsize=(1.6 + 1.1 * len(drawn), 0.9 + 0.45 * len(rows_)))
        im = ax.imshow(S, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
        ax.set_xticks(range(len(drawn)), drawn, rotation=30, ha="right", fontsize=7)
        ax.set_yticks(range(len(rows_)), rows_, fontsize=7)
        for i in range(S.shape[0]):
            for j in range(S.shape[1]):
                if np.isfinite(S[i, j]):
                    ax.text(j, i, f"{S[i, j]:.2f}", ha="center", va="center", fontsize=6)
        fig.colorbar(im, ax=ax, label="Spearman rank correlation")
        ax.set_title("sensitivity of each metric to each drawn parameter", fontsize=8)
        fig.set_layout_engine("tight")  # applied when the figure is drawn
        figs["campaign_sensitivity"] = fig
        fr = report["sensitivity"]["failed"]
        order = sorted(drawn, key=lambda p: -abs(fr[p]["rho"] or 0.0))
        if len(order) >= 1:
            px = order[0]
            py = order[1] if len(order) > 1 else None
            fig, ax = subplots(1, 1, figsize=(5.0, 4.0))
            y = P[py] if py else M["final_position_error"]
            ax.scatter(P[px][~failed], y[~failed], s=4, c="C0", label="held", alpha=0.6)
            ax.scatter(P[px][failed], y[failed], s=6, c="C3", label="failed", alpha=0.8)
            ax.set_xlabel(px, fontsize=8)
            ax.set_ylabel(py if py else "final_position_error (m)", fontsize=8)
            ax.set_title("cases against the parameters the failures depend on most", fontsize=8)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
            fig.set_layout_engine("tight")  # applied when the figure is drawn
            figs["campaign_failures"] = fig
    return figs

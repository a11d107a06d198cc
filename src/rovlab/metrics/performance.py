"""Performance measures of a closed-loop run (paper 000 Table 1: two- and infinity-norms of the
velocity response per DOF; paper 001 Table 2: standard deviation of the pose), the verdict
``stable``, and the rule that ranks runs against each other.

``stable`` (documented criterion; every part is also reported on its own under ``verdict``):

* the run finished (no divergence; `rovlab.sim.simulate` raises on NaN or a physical bound);
* roll and pitch stay within ``tilt_limit`` (20 deg) throughout;
* the body velocities of the controlled DOFs have settled: ``|nu - nu_ref| < 1e-2`` (m/s,
  rad/s) over the last ``settle_window`` (5 s) with no growing trend (an uncontrolled DOF
  drifts with a current and is reported, not judged);
* for a position controller, at the end: the position error in the DOFs the vehicle controls,
  taken in the body frame (``J(eta)^-1 (eta_ref - eta)``, the error the controller can act on; for
  a vehicle controlling x, y and z it is the NED error's norm), within ``position_tol`` (0.02 m),
  and the heading error within ``heading_tol`` (0.02 rad) when the heading is controlled;
  a controlled roll or pitch within ``heading_tol`` too.
* for a velocity controller (``loop="velocity"``) the velocity criterion only.

Nothing else enters ``stable``.  Beside it the verdict says what the run was asked and what it
did, so that a run that merely sat still is not mistaken for a good one:

* ``exercised``: the scenario asked something of the controller: a set point away from the start
  or a velocity reference in a controlled DOF, a start in motion, a current, a tether or an
  external force (measurement noise alone is not: it does not move the vehicle);
* ``moved`` (a position loop with a set point away from the start): every controlled DOF with a
  step came at least `MOVE_FRACTION` (half) of the way to its set point at some time
  (``progress`` per DOF); None without a step;
* ``saturated_fraction``, ``saturation_ok``: the share of controller samples with a thruster at its
  limit, within `SATURATION_LIMIT` (10 %): beyond it the run saturates its way to the set point
  (bang-bang), and its norms say more about the thrust limits than about the controller;
* ``holdable``, ``cannot_hold`` (when the caller passes the `rovlab.sim.holding.holding_demand`
  of the run): whether the thrusters can supply the steady force the set point needs (per
  controlled DOF, jointly, and without tilting an uncontrolled roll or pitch beyond the tilt
  limit), and if not, why, in words; a run that cannot hold its set point says so as
  ``summary = "cannot hold: ..."``;
* ``summary``: one line: ``stable: ...``, ``cannot hold: ...``, ``did not move: ...`` or
  ``not stable: ...`` with the parts that failed.

Ranking (`RANKING_RULE`, `rank_key`, `rank_cases`, `best_case`): only runs that are ``stable``,
``exercised``, moved where they had a step (``moved`` not False), within the saturation limit and
holdable are ranked (``ranked``, and ``rank_reason`` saying why not), by ``two_norm_total`` (the
sum of the six per-DOF two-norms of the velocity error), lower first, then by
``final_position_error``.  A run that never moves the vehicle has zero velocity error and would
otherwise rank first.

Recorded samples.  A run recorded every k-th integration step (``simulate(...,
record_every=k)``, in the provenance) is measured on what was recorded: the two-norm integrates
e^2 over the recorded samples with each sample weighted by the interval to the next (the
rectangle rule, exact for k = 1 as before); ``inf_norm``, ``max_abs_thrust``, ``tilt_max_deg``
and ``progress`` are maxima over the recorded samples and ``max_abs_thrust_rate`` the largest
change between recorded samples over their interval, so with k > 1 they are lower bounds of
the step-level values; ``std_pose`` is over the recorded samples; the settle window holds at
least the last three recorded samples.  ``saturated_samples``, ``allocation_limited_samples``,
``infeasible_steps`` and ``saturated_fraction`` are counted on every controller sample by the
simulator, whatever is recorded.  ``record_every`` and ``record_interval`` (s) are reported.

A set point in a DOF the vehicle does not control (the default 1 m sway step on a vehicle
without sway thrust) cannot be served; such DOFs are listed under ``unserved`` and left out of
the position criterion, and the drift there is reported (``uncontrolled_error``).
"""

from __future__ import annotations

import json

import numpy as np

from rovlab.kinematics import body_pose_error
from rovlab.signals import DOF_WORDS, ETA_NAMES, NU_NAMES, TAU_NAMES, TAU_UNITS

#: defaults of the verdict (module docstring)
POSITION_TOL = 0.02
HEADING_TOL = 0.02
TILT_LIMIT_DEG = 20.0
#: the share of the way to its set point every stepped DOF must have come at some time ("moved")
MOVE_FRACTION = 0.5
#: the largest share of controller samples with a thruster at its limit a ranked run may have
SATURATION_LIMIT = 0.1
#: the rule `rank_cases` applies, in words (reported by the sweep summary)
RANKING_RULE = ("runs that are stable (the verdict's criterion), were asked something (exercised), moved "
                f"at least {MOVE_FRACTION:.0%} of the way to a set point step, had a thruster at its limit "
                f"in at most {SATURATION_LIMIT:.0%} of the samples and could hold their set point, ranked by "
                "two_norm_total (the sum of the per-DOF two-norms of nu - nu_ref), lower first, then by "
                "final_position_error; the others are not ranked")


def _scenario(result) -> dict:
    try:
        d = json.loads(result.provenance.get("scenario_json", "") or "{}")
    except (TypeError, ValueError):
        return {}
    return d if isinstance(d, dict) else {}


def _cannot_hold(holding, tilt_limit_deg: float) -> list:
    """What the holding demand (a `HoldingDemand` or its ``to_dict()``) says the thrusters cannot
    do, in words: a controlled DOF beyond its capacity, the controlled DOFs jointly beyond the
    thrusters, an uncontrolled roll or pitch tilted beyond the limit.  Warnings ("little is left
    for control") and uncontrolled translations are not reasons."""
    h = holding.to_dict() if hasattr(holding, "to_dict") else dict(holding)
    force, out = h.get("force", {}), []
    for dof, (lo, hi) in h.get("capacity", {}).items():
        i = ETA_NAMES.index(dof)
        f = float(force.get(TAU_NAMES[i], 0.0))
        if not lo - 1e-9 <= f <= hi + 1e-9:
            out.append(f"{dof} ({DOF_WORDS[i]}) needs {f:.3g} {TAU_UNITS[i]}, beyond the {lo:.3g}..{hi:.3g} "
                       f"{TAU_UNITS[i]} the thrusters deliver")
    use = float(h.get("utilisation", 0.0))
    if not out and use > 1.0:
        out.append(f"the controlled DOFs together need {100 * use:.0f} % of what the thrusters deliver jointly")
    for name, deg in h.get("tilt_deg", {}).items():
        if abs(deg) > tilt_limit_deg:
            word = DOF_WORDS[ETA_NAMES.index(name)] if name in ETA_NAMES else name
            out.append(f"the uncontrolled {word} ({name}) tilts by about {abs(deg):.0f} deg (static estimate, beyond "
                       f"{tilt_limit_deg:g} deg)")
    return out


def performance_metrics(result, vehicle, *, settle_window: float = 5.0, loop: str = "position",
                        position_tol: float = POSITION_TOL, heading_tol: float = HEADING_TOL,
                        tilt_limit_deg: float = TILT_LIMIT_DEG, holding=None,
                        saturation_limit: float = SATURATION_LIMIT) -> dict:
    """Metrics of a SimResult (the content of ``metrics.json``).

    two_norm / inf_norm : per DOF, of the velocity error nu - nu_ref, the two-norm as
        sqrt(integral e^2 dt) (a continuous-time L2 norm, so it does not grow with the sample rate)
    two_norm_total : their sum over the six DOFs (what `rank_cases` ranks by)
    std_pose : per pose DOF, the standard deviation over the run (paper 001 Table 2)
    stable, verdict : the criterion of the module docstring and its parts, with ``summary``
    ranked, rank_reason : whether `RANKING_RULE` ranks this run, and why not
    final_position_error : NED norm of the position error at the end (all three axes)
    infeasible_steps : samples in which the MPC's constraints were infeasible (softened or
        clipped; `rovlab.sim.simulate.infeasible_steps`)
    constraint_violations : samples where a delivered thrust exceeds its limit (the model
        saturates demands, so anything but 0 is a bug)
    saturated_samples, allocation_limited_samples : samples with a thrust demand at its limit, and
        samples whose commanded force the allocation could not meet within the limits
    record_every, record_interval : the record the metrics are computed on (module docstring)
    holding : the holding demand, when given (`rovlab.sim.holding.HoldingDemand` or its dict)
    """
    t = result.time
    n_t = t.size
    prov = result.provenance
    steps = np.diff(t)
    w = np.append(steps, steps[-1]) if steps.size else np.ones(1)
    X = result.groups["state"].values
    ref = result.groups["reference"].values
    e_nu = X[:, 0:6] - ref[:, 0:6]
    F = result.groups["thrust"].values
    dF = np.diff(F, axis=0) / steps[:, None] if steps.size else np.zeros((0, F.shape[1]))
    last = t >= t[-1] - settle_window
    if last.sum() < 3:
        last = np.arange(n_t) >= n_t - 3
    ch = vehicle.channels
    # settled about the velocity reference (zero for station keeping, a set point for tracking),
    # in the controlled DOFs: an uncontrolled one drifts with a current and cannot settle
    e_last = X[last][:, ch.index] - ref[last][:, ch.index]
    v_last = float(np.abs(e_last).max())
    first_half = float(np.abs(e_last[: max(1, last.sum() // 2)]).max())
    settled = bool(np.isfinite(X).all() and v_last < 1e-2 and v_last <= 1.5 * first_half + 1e-6)
    tilt = float(np.degrees(np.abs(X[:, 9:11]).max()))
    eb = body_pose_error(X[-1, 6:12], ref[-1, 6:12])
    trans = [i for i in ch.dofs if i < 3]
    pos_err = float(np.linalg.norm(eb[trans])) if trans else 0.0
    ang = [i for i in ch.dofs if i >= 3]
    ang_err = {ETA_NAMES[i]: float(abs(eb[i])) for i in ang}
    unserved = [ETA_NAMES[i] for i in ch.uncontrolled
                if i < 3 and np.abs(ref[:, 6 + i] - X[0, 6 + i]).max() > 1e-9
                or i >= 3 and np.abs(ref[:, 6 + i]).max() > 1e-9]
    verdict = {"finished": True, "tilt_max_deg": tilt, "tilt_ok": tilt <= tilt_limit_deg,
               "velocity_settled": settled, "velocity_error_last": v_last}
    if loop == "velocity":
        ok = verdict["tilt_ok"] and settled
    else:
        verdict.update({"position_error_controlled": pos_err, "position_ok": pos_err <= position_tol,
                        "angle_errors": ang_err,
                        "angles_ok": all(v <= heading_tol for v in ang_err.values())})
        ok = verdict["tilt_ok"] and settled and verdict["position_ok"] and verdict["angles_ok"]
    verdict["criterion"] = (f"no divergence, |roll|, |pitch| <= {tilt_limit_deg:g} deg, |nu - nu_ref| < 0.01 over "
                            f"the last {settle_window:g} s" + ("" if loop == "velocity" else
                            f", final controlled position error <= {position_tol:g} m and angle errors <= "
                            f"{heading_tol:g} rad (body frame)"))

    # ---- what the run was asked and what it did (not part of `stable`)
    sc = _scenario(result)
    idx = list(ch.dofs)
    step = np.zeros(6)
    for i in idx:
        d = ref[-1, 6 + i] - X[0, 6 + i]
        step[i] = (d + np.pi) % (2 * np.pi) - np.pi if i >= 3 else d
    stepped = [i for i in idx if abs(step[i]) > (position_tol if i < 3 else heading_tol)] if loop != "velocity" else []
    disturbed = bool(sc) and (float(np.asarray(sc.get("current", [0.0]))[0]) > 0 or bool(sc.get("tether"))
                              or bool(np.any(np.asarray(sc.get("external_wrench", [0.0]), float) != 0)))
    moving = bool(np.any(np.abs(ref[:, ch.index]) > 1e-12) or np.any(np.abs(X[0, ch.index]) > 1e-12))
    pose_asked = loop != "velocity" and any(np.abs(ref[:, 6 + i] - X[0, 6 + i]).max() > 1e-9 for i in idx)
    exercised = bool(stepped or pose_asked or moving or disturbed or not sc)
    progress = {}
    for i in stepped:
        travelled = X[:, 6 + i] - X[0, 6 + i]
        if i >= 3:
            travelled = (travelled + np.pi) % (2 * np.pi) - np.pi
        progress[ETA_NAMES[i]] = float(np.clip(np.max(travelled / step[i]), 0.0, None))
    moved = None if not stepped else bool(min(progress.values()) >= MOVE_FRACTION)
    n_samples = int(prov.get("controller_samples", 0)) or n_t
    sat = (int(prov["saturated_samples"]) if "saturated_samples" in prov else
           sum(int(e.split(" ")[3]) for e in result.events if e.startswith("thrust saturated")))
    sat_frac = sat / max(1, n_samples)
    cannot = _cannot_hold(holding, tilt_limit_deg) if holding is not None else []
    verdict.update({"exercised": exercised, "moved": moved, "progress": progress,
                    "saturated_fraction": sat_frac, "saturation_ok": sat_frac <= saturation_limit,
                    "holdable": not cannot, "cannot_hold": cannot})

    two = {n: float(np.sqrt(np.sum(e_nu[:, i] ** 2 * w))) for i, n in enumerate(NU_NAMES)}
    final_err = float(np.linalg.norm(X[-1, 6:9] - ref[-1, 6:9]))
    if cannot and not ok:
        summary = f"cannot hold: {'; '.join(cannot)}; the run ended {final_err:.3g} m from the set point"
    elif moved is False:
        summary = ("did not move: " + ", ".join(f"{k} came {100 * v:.0f} % of the way" for k, v in progress.items())
                   + f" to the set point (at least {MOVE_FRACTION:.0%} is asked)")
    elif ok:
        summary = "stable: " + verdict["criterion"]
    else:
        failed = []
        if not verdict["tilt_ok"]:
            failed.append(f"|roll| or |pitch| reached {tilt:.3g} deg (> {tilt_limit_deg:g})")
        if not settled:
            failed.append(f"the controlled velocities did not settle (|nu - nu_ref| up to {v_last:.3g} over the last "
                          f"{settle_window:g} s)")
        if loop != "velocity":
            if not verdict["position_ok"]:
                failed.append(f"the controlled position error is {pos_err:.3g} m (> {position_tol:g})")
            failed += [f"the {k} error is {v:.3g} rad (> {heading_tol:g})"
                       for k, v in ang_err.items() if v > heading_tol]
        summary = "not stable: " + "; ".join(failed)
    verdict["summary"] = summary
    reasons = [r for r, bad in (
        ("not stable", not ok),
        ("the scenario asks nothing of the controller (set point at the start, no current, tether or force)",
         not exercised),
        ("it did not move to its set point", moved is False),
        (f"a thruster was at its limit in {100 * sat_frac:.0f} % of the samples (> {100 * saturation_limit:.0f} %)",
         sat_frac > saturation_limit),
        ("it cannot hold its set point", bool(cannot))) if bad]
    fmax, fmin = vehicle.allocation.f_max, vehicle.allocation.f_min
    final_heading = float(abs((X[-1, 11] - ref[-1, 11] + np.pi) % (2 * np.pi) - np.pi))
    k_rec = int(prov.get("record_every", 1))
    out = {
        "stable": bool(ok),
        "verdict": verdict,
        "ranked": not reasons,
        "rank_reason": "ranked by two_norm_total" if not reasons else "not ranked: " + "; ".join(reasons),
        "controlled_dofs": list(ch.pose_names),
        "unserved": unserved,
        "uncontrolled_error": {ETA_NAMES[i]: float(abs(eb[i])) for i in ch.uncontrolled},
        "max_abs_thrust": float(np.abs(F).max()),
        "max_abs_thrust_rate": float(np.abs(dF).max()) if len(dF) else 0.0,
        "two_norm": two,
        "two_norm_total": float(sum(two.values())),
        "inf_norm": {n: float(np.abs(e_nu[:, i]).max()) for i, n in enumerate(NU_NAMES)},
        "std_pose": {n: float(np.std(X[:, 6 + i])) for i, n in enumerate(ETA_NAMES)},
        "final_position_error": final_err,
        "final_heading_error": final_heading,
        "constraint_violations": int(((F > fmax * (1 + 1e-9)) | (F < fmin * (1 + 1e-9))).any(axis=1).sum()),
        "infeasible_steps": int(prov.get("controller_infeasible_steps", 0)),
        "saturated_samples": sat,
        "allocation_limited_samples": int(prov.get("allocation_limited_samples", 0)),
        "record_every": k_rec,
        "record_interval": float(prov.get("record_interval", float(steps[0]) if steps.size else 0.0)),
    }
    if holding is not None:
        out["holding"] = holding.to_dict() if hasattr(holding, "to_dict") else dict(holding)
    return out


def rank_key(row: dict):
    """The sort key of `RANKING_RULE` for a metrics dict or a sweep summary row, or None when the
    run is not ranked (failed, or excluded by the rule)."""
    if row.get("status", "ok") != "ok" or not row.get("ranked"):
        return None
    total = row.get("two_norm_total")
    if total is None and isinstance(row.get("two_norm"), dict):
        vals = list(row["two_norm"].values())
        total = sum(vals) if all(v is not None for v in vals) else None
    if not isinstance(total, (int, float)) or not np.isfinite(total):
        return None
    fe = row.get("final_position_error")
    return (float(total), float(fe) if isinstance(fe, (int, float)) else np.inf)


def rank_cases(rows) -> list:
    """The rows `RANKING_RULE` ranks, best first (metrics dicts or sweep summary rows)."""
    keyed = [(rank_key(r), i, r) for i, r in enumerate(rows)]
    return [r for k, i, r in sorted((k, i, r) for k, i, r in keyed if k is not None)]


def best_case(rows):
    """The best row by `RANKING_RULE`, or None when no row is ranked."""
    ranked = rank_cases(rows)
    return ranked[0] if ranked else None


def _body_errors(eta, eta_ref):
    """`rovlab.kinematics.body_pose_error` of B poses at once (B, 6): the same formula, with the
    angle part T_Theta^-1 e in closed form."""
    e = eta_ref - eta
    e[:, 5] = (e[:, 5] + np.pi) % (2 * np.pi) - np.pi
    ph, th, ps = eta[:, 3], eta[:, 4], eta[:, 5]
    cph, sph, cth, sth, cps, sps = np.cos(ph), np.sin(ph), np.cos(th), np.sin(th), np.cos(ps), np.sin(ps)
    R = np.empty((eta.shape[0], 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cps * cth, -sps * cph + cps * sth * sph, sps * sph + cps * cph * sth
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sps * cth, cps * cph + sph * sth * sps, -cps * sph + sth * sps * cph
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sth, cth * sph, cth * cph
    out = np.empty_like(e)
    out[:, 0:3] = np.einsum("bji,bj->bi", R, e[:, 0:3])
    out[:, 3] = e[:, 3] - sth * e[:, 5]
    out[:, 4] = cph * e[:, 4] + cth * sph * e[:, 5]
    out[:, 5] = -sph * e[:, 4] + cth * cph * e[:, 5]
    return out


#: the metrics `batch_performance_metrics` gives, per vehicle
BATCH_METRICS = ("two_norm_total", "two_norm", "inf_norm", "std_pose", "final_position_error",
                 "final_heading_error", "max_abs_thrust", "tilt_max_deg", "velocity_error_last",
                 "position_error_controlled", "saturated_fraction", "stable", "diverged")


def batch_performance_metrics(batch, *, settle_window: float = 5.0, position_tol: float = POSITION_TOL,
                              heading_tol: float = HEADING_TOL, tilt_limit_deg: float = TILT_LIMIT_DEG,
                              loop: str = "position") -> dict:
    """The numeric metrics of `performance_metrics` and its ``stable`` criterion for every vehicle
    of a batch (`rovlab.sim.batch.BatchResult`), as arrays over the vehicles (`BATCH_METRICS`);
    per-DOF metrics are (B, 6) arrays.  The same definitions on the same recorded samples
    (tested against `performance_metrics` of each vehicle's `SimResult`); a diverged vehicle
    has NaN metrics, ``diverged`` True and ``stable`` False.
    """
    ds = batch.dataset
    t = ds["time"].values
    X = ds["state"].values
    ref = ds["reference"].values
    F = ds["thrust"].values
    B, n_t = X.shape[0], t.size
    steps = np.diff(t)
    w = np.append(steps, steps[-1]) if steps.size else np.ones(1)
    diverged = np.isfinite(ds["diverged_time"].values)
    e_nu = X[:, :, 0:6] - ref[:, :, 0:6]
    last = t >= t[-1] - settle_window
    if last.sum() < 3:
        last = np.arange(n_t) >= n_t - 3
    half = max(1, int(last.sum()) // 2)
    v_last = np.full(B, np.nan)
    first_half = np.full(B, np.nan)
    pos_err = np.zeros(B)
    ang_ok = np.ones(B, bool)
    eb = _body_errors(X[:, -1, 6:12].copy(), ref[:, -1, 6:12].copy())
    # the vehicles of a batch may control different DOFs: group them by their channels
    groups: dict = {}
    for b, v in enumerate(batch.vehicles):
        groups.setdefault(tuple(v.channels.dofs), []).append(b)
    for dofs, members in groups.items():
        idx = np.asarray(members)
        ch = np.asarray(dofs)
        e_last = np.abs(X[idx][:, last][:, :, ch] - ref[idx][:, last][:, :, ch])
        v_last[idx] = e_last.reshape(len(idx), -1).max(axis=1)
        first_half[idx] = e_last[:, :half].reshape(len(idx), -1).max(axis=1)
        trans = [i for i in dofs if i < 3]
        ang = [i for i in dofs if i >= 3]
        pos_err[idx] = np.linalg.norm(eb[idx][:, trans], axis=1) if trans else 0.0
        if ang:
            ang_ok[idx] = (np.abs(eb[idx][:, ang]) <= heading_tol).all(axis=1)
    finite = np.isfinite(X).all(axis=(1, 2))
    settled = finite & (v_last < 1e-2) & (v_last <= 1.5 * first_half + 1e-6)
    with np.errstate(invalid="ignore"):
        tilt = np.degrees(np.abs(X[:, :, 9:11]).max(axis=(1, 2)))
        ok = (tilt <= tilt_limit_deg) & settled
        if loop != "velocity":
            ok &= (pos_err <= position_tol) & ang_ok
    ok &= ~diverged
    two = np.sqrt(np.sum(e_nu ** 2 * w[None, :, None], axis=1))
    n_samples = int(ds.attrs.get("controller_samples", n_t))
    out = {
        "two_norm": two, "two_norm_total": two.sum(axis=1),
        "inf_norm": np.abs(e_nu).max(axis=1),
        "std_pose": np.std(X[:, :, 6:12], axis=1),
        "final_position_error": np.linalg.norm(X[:, -1, 6:9] - ref[:, -1, 6:9], axis=1),
        "final_heading_error": np.abs((X[:, -1, 11] - ref[:, -1, 11] + np.pi) % (2 * np.pi) - np.pi),
        "max_abs_thrust": np.abs(F).max(axis=(1, 2)), "tilt_max_deg": tilt, "velocity_error_last": v_last,
        "position_error_controlled": pos_err,
        "saturated_fraction": ds["saturated_samples"].values / max(1, n_samples),
        "stable": ok, "diverged": diverged,
    }
    for k in ("two_norm", "two_norm_total", "inf_norm", "std_pose", "final_position_error", "final_heading_error",
              "max_abs_thrust", "tilt_max_deg", "velocity_error_last", "position_error_controlled"):
        a = np.asarray(out[k], float)
        a[diverged] = np.nan
        out[k] = a
    return out

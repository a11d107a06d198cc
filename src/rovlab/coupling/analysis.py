"""The whole coupling analysis of a plant: measures over frequency, the three scalings at w0.

`analyze_response` takes a frequency response (a stack over a grid, or one measured matrix);
`analyze_vehicle` builds the plant from a vehicle first.  The result holds every array the
figures and ``analysis.json`` need; computing and plotting stay separate (DESIGN.md).

Plants of a vehicle (``plant=``), all from the hover linearisation with body velocities out:

* ``"tau_c"`` — commanded generalised force through T^+ and the thrusters (paper 001's
  B = M^-1 T G_T T^+): 6 x 6 but rank 4 for the RRC ROV II at every frequency, so everything
  that needs an inverse (RGA, condition numbers, Bauer) is reported as undefined, with a note;
* ``"tau"`` — generalised force, full rank (allocation handled separately);
* ``"actuated"`` — the square actuated channel: the commanded forces of the controlled DOFs to
  their velocities (`rovlab.linear.plants.velocity_plant`; for the RRC ROV II tau_c{X, Y, Z, N}
  -> nu{u, v, w, r}, paper 001's four DOF controlled with four thrusters).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from rovlab.coupling.block_dominance import offdiagonal_block_gain
from rovlab.coupling.conditioning import bauer_condition, condition_number, minimized_condition_number
from rovlab.coupling.dominance import column_dominance, dominance_norms, row_dominance
from rovlab.coupling.edmunds import edmunds_scaling
from rovlab.coupling.frequency import frequency_grid, frequency_response
from rovlab.coupling.one_norm import one_norm_scaling
from rovlab.coupling.perron_frobenius import perron_frobenius_scaling, perron_root_db
from rovlab.coupling.rga import RGAWarning, rga, rga_number
from rovlab.coupling.scaling import Scaling
from rovlab.errors import DesignError, InputError

PLANTS = ("tau_c", "tau", "actuated")
SCALINGS = ("edmunds", "one_norm", "perron_frobenius")


@dataclass(frozen=True)
class CouplingAnalysis:
    """Coupling measures of one plant, before and after each design scaling.

    Attributes
    ----------
    omega : (n_freq,) rad/s (length 1 for a single measured matrix)
    G : (n_freq, n, n) complex frequency response
    output_labels, input_labels : signal names
    omega0 : scaling frequency (rad/s); G0 = the response there
    rank : numerical rank of G0
    scalings : name -> Scaling (those that could be designed)
    notes : what could not be computed and why
    """

    omega: np.ndarray
    G: np.ndarray
    G0: np.ndarray
    output_labels: tuple
    input_labels: tuple
    omega0: float | None
    rank: int
    plant: str
    scalings: dict
    notes: list = field(default_factory=list)
    sys: object = None

    @property
    def n(self) -> int:
        return self.G.shape[1]

    @property
    def invertible(self) -> bool:
        return self.rank == self.n

    def scaled(self, name: str) -> np.ndarray:
        """Post G Pre over the grid for scaling ``name``."""
        return self.scalings[name].apply_matrix(self.G)

    def _paired(self, G):
        """G with its inputs reordered to the Edmunds pairing (diagonal = paired gains)."""
        oo, io = _pairing_orders(self.scalings.get("edmunds"), self.n)
        return np.asarray(G)[..., oo[:, None], io[None, :]]

    def natural_blocks(self, sizes) -> tuple:
        """Consecutive blocks of the given sizes in the original order (the 'before' partition)."""
        out, k = [], 0
        for s in sizes:
            out.append(tuple(range(k, k + s)))
            k += s
        return tuple(out)

    # ---------------------------------------------------------------------------- JSON
    def to_dict(self) -> dict:
        """The content of ``analysis.json`` (see `rovlab analyze`)."""
        # the pseudo-inverse RGA of a rank-deficient plant is explained once, in `notes`
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RGAWarning)
            return self._to_dict()

    def _to_dict(self) -> dict:
        n = self.n
        d: dict = {
            "plant": self.plant, "omega0": self.omega0, "rank": self.rank, "n": n,
            "output_labels": list(self.output_labels), "input_labels": list(self.input_labels),
            "G0": {"re": self.G0.real.tolist(), "im": self.G0.imag.tolist()},
            "notes": list(self.notes),
        }
        L = rga(self.G0)
        d["rga"] = {"re": L.real.tolist(), "im": L.imag.tolist(),
                    "pseudo_inverse_form": not self.invertible}
        pair = _pairing(self.scalings["edmunds"]) if "edmunds" in self.scalings else None
        # the RGA number of the pairing the analysis recommends (Edmunds'); identity kept alongside
        d["rga_number"] = float(rga_number(self.G0, pair))
        d["rga_number_identity_pairing"] = float(rga_number(self.G0))
        # a rank-deficient plant has no finite condition number; the computed one is round-off
        d["condition_number"] = _finite(condition_number(self.G0)) if self.invertible else None
        d["bauer_condition_number"] = _finite(bauer_condition(self.G0)[0]) if self.invertible else None
        # S&P App. A.3.5: the condition number left after the best choice of units (<= Bauer's)
        d["minimized_condition_number"] = (_finite(minimized_condition_number(self.G0)[0])
                                           if self.invertible else None)
        Gp0 = self._paired(self.G0)
        d["perron_root_db"] = float(perron_root_db(Gp0)) if np.all(np.diag(Gp0) != 0) else None
        d["unscaled"] = _dominance_summary(self.G0, self.G)
        for name, sc in self.scalings.items():
            Gs0 = sc.apply_matrix(self.G0)
            e = {
                "pre": np.asarray(sc.pre).tolist(), "post": np.asarray(sc.post).tolist(),
                "output_order": [int(i) for i in sc.output_order],
                "input_order": [int(i) for i in sc.input_order],
                "output_labels": list(sc.scaled_labels()[0]), "input_labels": list(sc.scaled_labels()[1]),
                "scaled": np.abs(Gs0).tolist(),
                **_dominance_summary(Gs0, sc.apply_matrix(self.G)),
                "condition_number": _finite(condition_number(Gs0)) if self.invertible else None,
            }
            if name == "edmunds":
                e["blocks"] = [list(map(int, b)) for b in sc.blocks]
                e["block_labels"] = [[sc.scaled_labels()[0][i] for i in b] for b in sc.blocks]
                e["rga_number_paired"] = float(rga_number(self.G0, _pairing(sc)))
                e["pairs"] = [[self.output_labels[o], self.input_labels[i]]
                              for o, i in zip(sc.output_order, sc.input_order)]
            d[name] = e
        if self.G.shape[0] > 1:
            d["frequency"] = self._frequency_dict()
        return d

    def _frequency_dict(self) -> dict:
        G = self.G
        out = {"omega": self.omega.tolist()}
        if self.invertible:
            out["condition_number"] = {"unscaled": _finite_list(condition_number(G))}
            for name in self.scalings:
                out["condition_number"][name] = _finite_list(condition_number(self.scaled(name)))
            kb = np.asarray(bauer_condition(G)[0], float)
            out["condition_number"]["bauer_optimal_inf_norm"] = _finite_list(kb)
            # the optimised 2-norm value costs a small BFGS run per frequency (~5 ms at 6 x 6):
            # computed on every k-th grid point, at most 40 of them
            step = max(1, G.shape[0] // 40)
            sub = np.arange(0, G.shape[0], step)
            out["minimized_condition_number"] = {
                "omega": self.omega[sub].tolist(),
                "value": _finite_list(minimized_condition_number(G[sub])[0]),
            }
        Gp = self._paired(G)
        if np.all(np.abs(np.diagonal(Gp, axis1=1, axis2=2)) > 0):
            out["perron_root_db"] = np.asarray(perron_root_db(Gp)).tolist()
        if "edmunds" in self.scalings:
            sc = self.scalings["edmunds"]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RGAWarning)
                out["rga_number"] = {"identity_pairing": np.asarray(rga_number(G)).tolist(),
                                     "edmunds_pairing": np.asarray(rga_number(G, _pairing(sc))).tolist()}
            sizes = [len(b) for b in sc.blocks]
            before = self.natural_blocks(sizes)
            out["block_offdiagonal_gain"] = {
                "before": np.asarray(offdiagonal_block_gain(G, before)).tolist(),
                "before_blocks": [[self.output_labels[i] for i in b] for b in before],
                "after": np.asarray(offdiagonal_block_gain(self.scaled("edmunds"), sc.blocks)).tolist(),
            }
        return out


def _pairing(sc: Scaling) -> list:
    """Output i paired with input pairing[i], in the original indices (for rga_number)."""
    p = [0] * len(sc.output_order)
    for o, i in zip(sc.output_order, sc.input_order):
        p[int(o)] = int(i)
    return p


def _finite(x):
    x = float(x)
    return x if np.isfinite(x) else None


def _finite_list(a):
    return [v if np.isfinite(v) else None for v in np.asarray(a, float).tolist()]


def _dominance_summary(G0, G) -> dict:
    r0, c0 = row_dominance(G0), column_dominance(G0)
    rn, cn = dominance_norms(row_dominance(G)), dominance_norms(column_dominance(G))
    return {"row_dominance": _finite_list(r0), "column_dominance": _finite_list(c0),
            "row_2norm": _finite(rn["two_norm"]), "col_2norm": _finite(cn["two_norm"])}


def plant_model(vehicle, plant: str = "tau_c"):
    """(StateSpace, output labels, input labels) of a vehicle's velocity plant at hover."""
    from rovlab.linear.linearize import linearize

    if plant not in PLANTS:
        raise InputError(f"plant: {plant!r}; choose one of {', '.join(PLANTS)}")
    inputs = "tau" if plant == "tau" else "tau_c"
    lm = linearize(vehicle, inputs=inputs, outputs="nu")
    sys = lm.sys
    if plant == "actuated":
        # the commanded forces of the controlled DOFs -> their velocities (X, Y, Z, N -> u, v, w, r
        # for the RRC ROV II), square whatever the number of thrusters
        from rovlab.linear.plants import velocity_plant

        sys = velocity_plant(vehicle, inputs="tau_c", thruster_states=False).sys
    return sys, tuple(sys.output_labels), tuple(sys.input_labels)


def analyze_response(G, omega, *, omega0=None, output_labels, input_labels, blocks=(3, 3), plant="matrix",
                     G0=None, sys=None) -> CouplingAnalysis:
    """Analyse a frequency response (n_freq, n, n) on ``omega``, scaling at ``omega0``.

    ``G0`` defaults to the response at the grid point nearest ``omega0`` (exact when the caller
    passes it).  Scalings that cannot be designed for this plant are left out with a note.
    """
    G = np.asarray(G, complex)
    if G.ndim == 2:
        G = G[None]
    n = G.shape[1]
    if G.shape[2] != n:
        raise InputError(f"the coupling analysis needs a square plant, got {G.shape[1]} x {G.shape[2]}")
    omega = np.atleast_1d(np.asarray(omega, float))
    if G0 is None:
        G0 = G[int(np.argmin(np.abs(omega - (omega0 if omega0 is not None else omega[0]))))]
    G0 = np.asarray(G0, complex)
    mag = np.abs(G0[G0 != 0])
    if mag.size and (mag.max() > 1e150 or mag.min() < 1e-150 or mag.max() / mag.min() > 1e200):
        raise InputError(f"the gain matrix spans {mag.min():.3g} .. {mag.max():.3g}: too many orders of "
                         "magnitude for the analysis; rescale it (units) or set negligible entries to 0")
    sv = np.linalg.svd(G0, compute_uv=False)
    rank = int((sv > n * np.finfo(float).eps * 1e3 * sv[0]).sum())
    notes = []
    if rank < n:
        hint = ("; analyse the 'actuated' plant (the square actuated channel) or the 'tau' plant (the "
                "generalised-force plant) for those" if plant == "tau_c" else "")
        notes.append(f"the plant has rank {rank} < {n} at w0: the RGA uses the pseudo-inverse form, "
                     f"condition numbers are infinite and Bauer's scaling is undefined{hint}")
    if blocks is not None and sum(blocks) != n:
        raise InputError(f"blocks {','.join(map(str, blocks))} do not add up to the {n} channels")
    scalings = {}
    designs = {
        "edmunds": lambda **kw: edmunds_scaling(G0, omega0, blocks=blocks, output_labels=output_labels,
                                                input_labels=input_labels, **kw),
        "one_norm": lambda **kw: one_norm_scaling(G0, omega0, output_labels=output_labels,
                                                  input_labels=input_labels, **kw),
    }
    for name, fn in designs.items():
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                try:
                    scalings[name] = fn()
                except DesignError as exc:
                    if "total support" not in str(exc) or name == "perron_frobenius":
                        raise
                    # exact structural zeros (e.g. the actuated channel: no X -> v path) leave
                    # no exact doubly stochastic scaling; flooring them gives the nearest one
                    floor = 1e-9 * float(np.abs(G0).max())
                    scalings[name] = fn(zero_floor=floor)
                    notes.append(f"{name}: |G0| has structural zeros without total support; balanced "
                                 f"approximately with zeros floored at {floor:.3g}")
        except (DesignError, InputError) as exc:
            notes.append(f"{name}: not designed: {exc}")
    try:
        scalings["perron_frobenius"] = _paired_perron_frobenius(G0, omega0, output_labels, input_labels,
                                                                scalings.get("edmunds"))
    except (DesignError, InputError) as exc:
        notes.append(f"perron_frobenius: not designed: {exc}")
    return CouplingAnalysis(omega, G, G0, tuple(output_labels), tuple(input_labels), omega0, rank, plant,
                            scalings, notes, sys)


def _pairing_orders(sc: Scaling | None, n: int):
    """(output order, input order) of a pairing: the Edmunds pairs, or the identity."""
    if sc is None:
        return np.arange(n), np.arange(n)
    return np.asarray(sc.output_order, int), np.asarray(sc.input_order, int)


def _paired_perron_frobenius(G0, omega0, outs, ins, edmunds: Scaling | None) -> Scaling:
    """Mees' scaling of G0 after pairing its inputs with its outputs (Edmunds' assignment).

    G_d must be the paired gains: on the file's own column order the result (and the 6.02 dB
    verdict) would depend on how the inputs happen to be listed.  For the original plant:
    Post = Post_p E_o, Pre = E_i^T Pre_p with E_o, E_i the pairing permutations.
    """
    n = G0.shape[0]
    oo, io = _pairing_orders(edmunds, n)
    Gp = G0[np.ix_(oo, io)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sp = perron_frobenius_scaling(Gp, omega0, output_labels=[outs[i] for i in oo],
                                      input_labels=[ins[j] for j in io])
    Eo = np.eye(n)[oo]
    Ei = np.eye(n)[io]
    info = dict(sp.info, pairing="edmunds" if edmunds is not None else "identity")
    return Scaling(method=sp.method, omega0=omega0, pre=Ei.T @ np.asarray(sp.pre), post=np.asarray(sp.post) @ Eo,
                   output_order=tuple(int(i) for i in oo), input_order=tuple(int(i) for i in io), blocks=None,
                   output_labels=tuple(outs), input_labels=tuple(ins), info=info)


def analyze_vehicle(vehicle, *, plant: str = "tau_c", omega0: float, omega=None,
                    blocks=(3, 3)) -> CouplingAnalysis:
    """The coupling analysis of a vehicle's hover velocity plant (see module docstring).

    Parameters
    ----------
    vehicle : Vehicle
    plant : {"tau_c", "tau", "actuated"}
    omega0 : float
        Scaling frequency (rad/s).
    omega : array_like, optional
        The frequency grid (rad/s, finite, > 0); default `frequency_grid` (1000 points).
    blocks : tuple of int or None
        Block sizes of the Edmunds partition; they must add up to the plant's channels.

    Returns
    -------
    CouplingAnalysis

    Raises
    ------
    InputError
        A bad plant, grid or block partition; or a grid whose analysis would not fit in the
        memory here (`rovlab.coupling.sizes.check_analysis_size`: the estimate and the grid that
        fits), refused before the response is computed.
    """
    from rovlab.coupling.sizes import check_analysis_size

    sys, outs, ins = plant_model(vehicle, plant)
    omega = frequency_grid() if omega is None else np.asarray(omega, float)
    if omega.ndim != 1 or omega.size < 1:
        raise InputError(f"analyze_vehicle: omega must be a 1-D grid of frequencies (rad/s), got shape "
                         f"{omega.shape}")
    # from the sizes alone, before the grid's values are looked at (a check over a huge grid
    # would itself allocate) and before the response is computed
    check_analysis_size(int(omega.size), len(outs), len(ins), option="a shorter omega grid")
    if not (np.all(np.isfinite(omega)) and np.all(omega > 0)):
        raise InputError("analyze_vehicle: omega must hold finite frequencies > 0 (rad/s)")
    if blocks is not None and sum(blocks) != len(outs):
        raise InputError(f"blocks {','.join(map(str, blocks))} do not add up to the {len(outs)} "
                         f"channels of the {plant} plant")
    G = frequency_response(sys, omega)
    G0 = frequency_response(sys, float(omega0))
    return analyze_response(G, omega, omega0=float(omega0), output_labels=outs, input_labels=ins, blocks=blocks,
                            plant=plant, G0=G0, sys=sys)


def lowest_condition_frequency(an: CouplingAnalysis, scaling: str = "unscaled") -> float:
    """The grid frequency of lowest condition number (how paper 000 chose 10 rad/s)."""
    if not an.invertible:
        raise DesignError("the condition number is infinite at every frequency (rank-deficient plant); "
                          "pick omega0 on the actuated or generalised-force plant")
    k = np.asarray(condition_number(an.G if scaling == "unscaled" else an.scaled(scaling)), float)
    if not np.isfinite(k).any():
        raise DesignError("the condition number is infinite at every frequency (rank-deficient plant); "
                          "pick omega0 on the actuated or generalised-force plant")
    return float(an.omega[int(np.nanargmin(np.where(np.isfinite(k), k, np.nan)))])


def scale_plant(plant, *, method: str = "edmunds", omega0: float, blocks="auto"):
    """The design scaling of a vehicle plant (`rovlab.linear.plants.Plant`) at ``omega0`` (rad/s).

    ``method="edmunds"``: balancing, pairing and the block partition (``blocks="auto"``: the finest
    block-dominant partition Edmunds' search finds; or sizes such as ``(2, 2)``).  Exact
    structural zeros of the gain (a channel with no path from an input) are floored at 1e-9 of
    the largest gain, as in `analyze_response`, since such a pattern has no exact balance.

    Returns
    -------
    rovlab.coupling.scaling.Scaling
    """
    if method != "edmunds":
        raise InputError(f"scale_plant: method = {method!r}; the designs use 'edmunds'")
    if not (np.isfinite(omega0) and omega0 > 0):
        raise InputError(f"scale_plant: omega0 = {omega0!r} must be a positive frequency (rad/s)")
    sys = plant.sys
    if sys.ninputs != sys.noutputs:
        raise InputError(f"scale_plant: the plant has {sys.ninputs} inputs and {sys.noutputs} outputs; "
                         "Edmunds scaling pairs inputs with outputs and needs a square plant")
    G0 = frequency_response(sys, float(omega0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return edmunds_scaling(G0, float(omega0), blocks=blocks, output_labels=tuple(sys.output_labels),
                               input_labels=tuple(sys.input_labels),
                               zero_floor=1e-9 * float(np.abs(G0).max()))

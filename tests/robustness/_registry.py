"""Every ``rovlab`` command and its options, for the robustness tests.

A new command joins the tests by being listed in `COMMANDS`: the option tests feed it each of its
`Command.bad` options and require exit 2, a message naming the culprit and no work started; if it
takes ``--out`` the output-folder and fault tests run it on folders holding a user's file, another
command's result, a read-only or full disk, and so on, and the concurrent-writer tests run two of
it at once on one folder (the second refused, naming the first one's pid; the first held in its
`Command.work` until then).

Placeholders in argument lists: ``{spec}`` (a two-case sweep spec), ``{scheduler}`` (the address of
the shared dask cluster), ``{matrix}`` (a 2 x 2 gain matrix file), ``{tmp}`` (the test's temporary
folder).
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass, field
from pathlib import Path

SEED_TOO_BIG = str(2**64)


@dataclass(frozen=True)
class Command:
    """One command of the ``rovlab`` CLI.

    Attributes
    ----------
    name : str
        How tests are named (``simulate``, ``bench-sim``).
    argv : tuple
        A quick successful run, without ``--out``.
    kind : str or None
        The output folder's manifest kind; None: the command takes no ``--out``.
    writes : tuple
        Files a run puts in ``--out`` (checked after a run).
    work : tuple
        ``module:attribute`` where the work starts; the option tests make it fail, so an option
        found only after the work has begun fails the test.
    bad : tuple of (args, culprit)
        Options that must be refused (exit 2) before the work, with a word the message must hold.
    fast : str or None
        The name of a fixture that makes a run quick in this process (reproduce: two tiny stages).
    cluster : bool
        A run needs the shared dask cluster (``{scheduler}``).
    """

    name: str
    argv: tuple
    kind: str | None = None
    writes: tuple = ()
    work: tuple = ()
    bad: tuple = ()
    fast: str | None = None
    cluster: bool = False
    #: what the option tests append the bad options to (default: `argv`)
    base: tuple | None = None
    #: whole argument lists that must be refused, with their culprit
    bad_argv: tuple = ()

    @property
    def takes_out(self) -> bool:
        return self.kind is not None


COMMANDS = [
    Command("vehicle-show", ("vehicle", "show", "--json"), work=("rovlab.cli.vehicle:vehicle_summary",),
            base=("vehicle", "show"), bad=((("/no/such/vehicle.toml",), "/no/such/vehicle.toml"),
                                           (("{tmp}/bad_vehicle.toml",), "rigid_body.mass"))),
    Command("bench-sim", ("bench", "sim", "--json"), work=("rovlab.bench.sim:run",),
            bad=((("--repeat", "0"), "--repeat"), (("--repeat", "100000"), "--repeat"),
                 (("--repeat", "many"), "--repeat"), (("--peer-seconds", "0"), "--peer-seconds"),
                 (("--peer-seconds", "nan"), "--peer-seconds"), (("--peer-seconds", "61"), "--peer-seconds"))),
    Command("bench-analysis", ("bench", "analysis", "--json"), work=("rovlab.bench.analysis:run",),
            bad=((("--repeat", "0"), "--repeat"), (("--repeat", "100000"), "--repeat"))),
    Command("bench-mpc", ("bench", "mpc", "--json"), work=("rovlab.bench.mpc:run",),
            bad=((("--repeat", "5"), "--repeat"), (("--repeat", "100000000"), "--repeat"))),
    Command("bench-hinf", ("bench", "hinf", "--json"), work=("rovlab.bench.hinf:run",),
            bad=((("--repeat", "0"), "--repeat"), (("--repeat", "100000"), "--repeat"))),
    Command(
        "simulate", ("simulate", "--duration", "1", "--formats", "csv", "--figures", "png"), kind="simulate",
        writes=("result.csv", "summary.json", "metrics.json", "design.json", "pose.png"),
        work=("rovlab.sim.simulate:simulate", "rovlab.presets:design_controller"),
        bad=(
            (("--formats", ","), "--formats"), (("--formats", ""), "--formats"),
            (("--formats", "nc,xls"), "--formats"), (("--figures", "svg"), "--figures"),
            (("--figures", ","), "--figures"),
            (("--seed", SEED_TOO_BIG), "--seed"), (("--seed", "-1"), "--seed"),
            (("--seed", "abc"), "--seed"),
            (("--duration", "nan"), "--duration"), (("--duration", "-1"), "--duration"),
            (("--duration", "inf"), "--duration"),
            (("--dt", "0"), "--dt"), (("--controller-dt", "inf"), "--controller-dt"),
            (("--noise", "-0.1"), "--noise"), (("--noise", "nan"), "--noise"),
            (("--drift-time", "-1"), "--drift-time"),
            (("--controller", "pidd"), "--controller"), (("--thruster-model", "jet"), "--thruster-model"),
            (("--tether-model", "rope"), "--tether-model"), (("--scenario", "{tmp}/none.toml"), "--scenario"),
            (("--scenario", "storm"), "storm"),
            (("--setpoint", "1,2"), "--setpoint"), (("--current", "fast,0,0"), "--current"),
            (("--current", "-1,0,0"), "--current"), (("--boat-drift", "1"), "--boat-drift"),
            (("--set", "Kp"), "--set"), (("--thrust", "1,1,1,1"), "--thrust/--voltage"),
            (("--controller", "open-loop"), "exactly one of --thrust or --voltage"),
            (("--controller", "open-loop", "--set", "Kp=1", "--thrust", "0,0,0,0"), "--set"),
            (("--vehicle", "{tmp}/none.toml"), "none.toml"),
        )),
    Command(
        "linearize", ("linearize", "--no-validate"), kind="linearize",
        writes=("linear_model.json", "linear_model.mat"),
        work=("rovlab.linear.linearize:linearize", "rovlab.studies.linear_validation:linear_vs_nonlinear"),
        bad=(
            (("--at", "moon"), "--at"), (("--inputs", "volts"), "--inputs"), (("--outputs", "x"), "--outputs"),
            (("--method", "forward"), "--method"), (("--at", "velocity", "--nu0", "1,2"), "--nu0"),
            (("--nu0", "0.1,0,0,0,0,0"), "--nu0"), (("--at", "current"), "--current"),
            (("--at", "current", "--current", "1,x,0"), "--current"),
            (("--validate", "--duration", "nan"), "--duration"), (("--validate", "--duration", "-1"), "--duration"),
            (("--validate", "--duration", "0.005"), "--duration"),
            (("--thruster-states", "--inputs", "tau"), "--thruster-states"), (("--figures", "jpg"), "--figures"),
            (("--vehicle", "{tmp}/none.toml"), "none.toml"),
        )),
    Command(
        "analyze", ("analyze", "--matrix", "{matrix}"), kind="analyze", writes=("analysis.json", "figures"),
        base=("analyze", "--n-omega", "40"),
        work=("rovlab.coupling.analysis:analyze_vehicle", "rovlab.coupling.analysis:analyze_response"),
        bad=(
            (("--plant", "rov"), "--plant"), (("--omega0", "0"), "--omega0"), (("--omega0", "nan"), "--omega0"),
            (("--omega-min", "nan"), "--omega-min"), (("--omega-max", "-1"), "--omega-max"),
            (("--n-omega", "1"), "--n-omega"), (("--n-omega", "1000000000"), "--n-omega"),
            (("--blocks", "a,b"), "--blocks"), (("--blocks", "0,6"), "--blocks"), (("--blocks", "2,2"), "--blocks"),
            (("--figures", "png,none"), "--figures"),
            (("--matrix", "{tmp}/none.csv"), "--matrix"),
            (("--matrix", "{tmp}/none.csv", "--vehicle", "rrc_rov2"), "--vehicle or --matrix"),
        )),
    Command(
        "reproduce", ("reproduce", "--quick"), kind="reproduce",
        writes=("results.json", "REPRODUCTION.md", "index.html", "timings.json"),
        work=("rovlab.studies.reproduce:reproduce",), fast="tiny_reproduce",
        bad=(
            (("--only", "paper002"), "--only"), (("--seed", "-1"), "--seed"), (("--seed", SEED_TOO_BIG), "--seed"),
            (("--figures", "gif"), "--figures"),
            (("--vehicle", "{tmp}/none.toml"), "none.toml"),
        )),
    Command(
        "sweep", ("sweep", "{spec}", "--scheduler", "{scheduler}"), kind="sweep",
        writes=("spec.json", "summary.csv", "summary.json", "summary.png", "cases/c0000.json"),
        work=("rovlab.cli.sweep:run_sweep",), cluster=True, base=("sweep", "{spec}"),
        bad=(
            (("--workers", "0"), "--workers"), (("--workers", "100000"), "--workers"),
            (("--scheduler", "not an address"), "--scheduler"), (("--scheduler", "tcp://host:99999"), "--scheduler"),
            (("--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"), "--workers"),
            (("--figures", "pdf"), "--figures"),
        ),
        bad_argv=(
            (("sweep", "{tmp}/none.toml"), "none.toml"),
            (("sweep", "{bad_spec}"), "scenario_overrides"),
        )),
]

OUT_COMMANDS = [c for c in COMMANDS if c.takes_out]

#: two short cases: 2 s of a 0.05 s controller each
SWEEP_SPEC = """
controller = "pid"
controller_dt = 0.05
scenario = "station-keeping-step"
[scenario_overrides]
duration = {duration}
[grid]
"controller.Kp" = {gains}
"""


def write_spec(folder: Path, name: str = "sweep.toml", duration: float = 2.0, gains=(100, 150)) -> Path:
    p = Path(folder) / name
    p.write_text(textwrap.dedent(SWEEP_SPEC.format(duration=duration, gains=list(gains))))
    return p


def expand(args, **values) -> list[str]:
    return [str(a).format(**values) if "{" in str(a) else str(a) for a in args]


def by_name(name: str) -> Command:
    return next(c for c in COMMANDS if c.name == name)


@dataclass
class Ran:
    code: int
    err: str
    out: str = ""
    extra: dict = field(default_factory=dict)

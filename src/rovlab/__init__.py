"""rovlab: model, analyse, decouple and control open-frame ROVs.

The data flow, and the names ``import rovlab as rl`` gives for each step::

    vehicle file (TOML)      rl.Vehicle.from_file("my_rov.toml")   (or a shipped name: "bluerov2_heavy")
      -> channels            vehicle.channels: the DOFs its thrusters and hydrostatics let it control
      -> allocation          vehicle.allocator (rl.ThrustAllocator): tau_c -> thrust within the limits
      -> linearisation       rl.linearize(vehicle, rl.OperatingPoint.hover(), inputs="thrust")
      -> plant               rl.velocity_plant(vehicle): named StateSpace of the controlled DOFs, built once
      -> coupling, scaling   rl.analyze_vehicle(vehicle, omega0=2.0); rl.scale_plant(plant, omega0=2.0)
      -> design              rl.design_controller(vehicle, "mpc", params={"N": 6}) or a design object
                             (rl.PIDDesign(dt=0.01).design(plant)) whose defaults follow the vehicle
      -> simulation          rl.simulate(vehicle, design.controller, rl.station_keeping_step())
      -> metrics, figures    rl.performance_metrics(result, vehicle); rl.plot_states(result)
      -> studies             rl.run_sweep("sweep.toml", "out/"); rl.reproduce("report/", vehicle_path=...)

Every name is imported on first use (PEP 562), so ``import rovlab`` stays light and never touches
matplotlib's backend.
"""

# ``_signal``, ``os`` and ``sys`` are loaded by the interpreter's own start: importing them costs
# nothing, so no interrupt can land between this module's first line and its handler below
# (``signal`` is not: its import, ~0.6 ms, was a window in which Ctrl-C gave a traceback)
import _signal
import os as _os
import sys as _sys


def _starting_as_command() -> bool:
    """This process is the ``rovlab`` command starting (its console script, or ``python -m
    rovlab.cli``), not a Python program importing rovlab, nor a worker process that the command
    started (a spawned child runs the parent's main script with the parent's argv, but its own
    command line ends in ``--multiprocessing-fork``).  Cheap: it runs on every import."""
    orig = getattr(_sys, "orig_argv", [])
    if "--multiprocessing-fork" in orig:
        return False
    argv0 = _os.path.basename(_sys.argv[0]) if _sys.argv else ""
    return argv0 in ("rovlab", "rovlab.exe") or any(a == "-m" and b == "rovlab.cli" for a, b in zip(orig, orig[1:]))


def _interrupted_while_starting(signum, frame):  # pragma: no cover - timing
    # nothing can have been written yet: say so and stop, without a traceback from an import
    _os.write(2, b"rovlab: interrupted (while starting; nothing was written)\n")
    _os._exit(130)


# Before anything else is imported (importlib.metadata below, then the command line's typer, rich,
# numpy: about 0.3 s), so that Ctrl-C or SIGTERM at any moment of a ``rovlab`` command's start is
# one line and exit 130, not a KeyboardInterrupt traceback from an import.  `rovlab.cli.main`
# installs the command's own handler when it starts.  (The interpreter's own start, before this
# package is imported, is beyond any program's reach.)
if _starting_as_command():
    try:
        for _s in (_signal.SIGINT, _signal.SIGTERM):
            _signal.signal(_s, _interrupted_while_starting)
    except ValueError:  # pragma: no cover - not the main thread
        pass

from importlib import import_module  # noqa: E402
from importlib.metadata import PackageNotFoundError, version as _version  # noqa: E402

try:
    __version__ = _version("rovlab")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

from rovlab.errors import DesignError, InputError, RovlabError, SimulationDiverged, VehicleFileError  # noqa: E402

#: public name -> module that defines it
_API = {
    # vehicles and the model
    "Vehicle": "rovlab.model.vehicle",
    "VehicleSpec": "rovlab.vehicles.spec",
    "shipped_vehicles": "rovlab.vehicles.spec",
    "ThrustAllocator": "rovlab.model.allocation",
    # signals and channels
    "Channels": "rovlab.signals",
    "controlled_dofs": "rovlab.signals",
    # linearisation and plants
    "OperatingPoint": "rovlab.linear.linearize",
    "linearize": "rovlab.linear.linearize",
    "Plant": "rovlab.linear.plants",
    "velocity_plant": "rovlab.linear.plants",
    # coupling measures and scalings
    "analyze_vehicle": "rovlab.coupling.analysis",
    "analyze_response": "rovlab.coupling.analysis",
    "scale_plant": "rovlab.coupling.analysis",
    "edmunds_scaling": "rovlab.coupling.edmunds",
    "one_norm_scaling": "rovlab.coupling.one_norm",
    "perron_frobenius_scaling": "rovlab.coupling.perron_frobenius",
    "rga": "rovlab.coupling.rga",
    "frequency_response": "rovlab.coupling.frequency",
    # designs
    "design_controller": "rovlab.presets",
    "CONTROLLERS": "rovlab.presets",
    "PDStationKeepingDesign": "rovlab.control.pd",
    "PIDDesign": "rovlab.control.pid",
    "PPICascadeDesign": "rovlab.control.cascade",
    "PDOuterCascade": "rovlab.control.cascade",
    "SlidingModeDesign": "rovlab.control.sliding_mode",
    "FuzzyPDDesign": "rovlab.control.fuzzy",
    "HinfMixedSensitivityDesign": "rovlab.control.hinf",
    "LQGLTRDesign": "rovlab.control.lqg_ltr",
    "LaguerreMPCDesign": "rovlab.control.mpc.laguerre_mpc",
    "DecentralizedMPCDesign": "rovlab.control.mpc.decentralized",
    # scenarios, simulation, metrics
    "Scenario": "rovlab.sim.scenario",
    "station_keeping_step": "rovlab.sim.scenario",
    "load_scenario": "rovlab.sim.scenario",
    "simulate": "rovlab.sim.simulate",
    "SimResult": "rovlab.sim.result",
    "performance_metrics": "rovlab.metrics.performance",
    # studies
    "run_sweep": "rovlab.studies.sweep.engine",
    "load_sweep_spec": "rovlab.studies.sweep.spec",
    "reproduce": "rovlab.studies.reproduce",
    # figures
    "plot_states": "rovlab.plot",
    "plot_thrust": "rovlab.plot",
    "plot_nyquist_array": "rovlab.plot",
    "save_figure": "rovlab.plot",
}

__all__ = sorted(_API) + ["RovlabError", "VehicleFileError", "InputError", "DesignError",
                          "SimulationDiverged", "__version__"]


def __getattr__(name):
    if name in _API:
        value = getattr(import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rovlab' has no attribute {name!r}")


def __dir__():
    return __all__

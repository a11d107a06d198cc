"""What every ``rovlab`` command shares: the typer apps, the consoles, the option parsers and
checkers (every option is checked before any work, and a bad one is named with what it allows)
and the output-folder handling of the commands that take ``--out``."""

from __future__ import annotations

import contextlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Optional

import numpy as np
import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from rovlab.errors import InputError
from rovlab._validate import FIGURE_FORMATS, figure_formats, format_list

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Model, analyse, decouple and control open-frame ROVs.")
vehicle_app = typer.Typer(no_args_is_help=True, help="Inspect vehicle files.")
bench_app = typer.Typer(no_args_is_help=True, help="Speed against the libraries a user would otherwise use.")
app.add_typer(vehicle_app, name="vehicle")
app.add_typer(bench_app, name="bench")

out_console = Console()
# soft_wrap: one message per line, never re-wrapped at 80 columns when piped to a file or grep
err_console = Console(stderr=True, soft_wrap=True)



def _shipped_names() -> str:
    # the data folder itself (rovlab.vehicles.spec.shipped_vehicles without importing pydantic:
    # the help must stay fast)
    from importlib import resources

    d = resources.files("rovlab.vehicles") / "data"
    return ", ".join(sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml")))


#: the --vehicle help every command shows
VEHICLE_HELP = f"Vehicle file, or the name of a shipped vehicle ({_shipped_names()}); default: rrc_rov2."


def _floats(text: Optional[str], n: int, option: str) -> Optional[np.ndarray]:
    """Parse 'a,b,c' into n floats, naming the option on error."""
    if text is None:
        return None
    parts = [p.strip() for p in text.split(",")]
    try:
        vals = np.array([float(p) for p in parts])
    except ValueError:
        raise InputError(f"{option}: expected {n} comma-separated numbers, got {text!r}") from None
    if vals.size != n or not np.isfinite(vals).all():
        raise InputError(f"{option}: expected {n} finite comma-separated numbers, got {text!r}")
    return vals


def _current(text: Optional[str]) -> tuple:
    """--current SPEED,ATTACK,SIDESLIP with the angles in degrees (converted once, here)."""
    v = _floats(text, 3, "--current")
    if v is None:
        return (0.0, 0.0, 0.0)
    if v[0] < 0:
        raise InputError("--current: speed must be >= 0 m/s")
    return (float(v[0]), math.radians(v[1]), math.radians(v[2]))


def _parse_assignment(text: str) -> tuple:
    """``"NAME=VALUE"`` -> (NAME, value); VALUE is read as JSON (numbers, lists, true/false) and
    otherwise kept as a string (``order=hsv``, ``weights=textbook``)."""
    if not isinstance(text, str) or "=" not in text:
        raise InputError(f"--set: {text!r}; expected NAME=VALUE (e.g. Kp=1.5 or Kp=[1,1,2,0.5])")
    name, _, raw = text.partition("=")
    name, raw = name.strip(), raw.strip()
    if not name or not raw:
        raise InputError(f"--set: {text!r}; expected NAME=VALUE")
    try:
        value = json.loads(raw)
    except ValueError:
        if raw.lower() in ("inf", "+inf"):
            value = float("inf")
        else:
            value = raw
    return name, value


def _load(vehicle: Optional[Path], thruster_model: Optional[str] = None):
    from rovlab.model.vehicle import Vehicle

    return Vehicle.from_file(vehicle, thruster_model=thruster_model)


def _progress():
    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                    TimeElapsedColumn(), console=err_console, transient=False,
                    disable=not err_console.is_terminal)


def _emit(result: dict, as_json: bool, human) -> None:
    """Print a bench result as one JSON object, or through ``human(result)`` as text."""
    if as_json:
        out_console.file.write(json.dumps(result, indent=2, default=str) + "\n")
    else:
        human(result)


# ----------------------------------------------------------------------------- option checks
#: a seed is a whole number that fits a signed 64-bit integer (netCDF attributes, numpy)
SEED_MAX = 2**63 - 1


def _choice(value: Optional[str], option: str, allowed) -> Optional[str]:
    """``value`` if it is one of ``allowed`` (None passes), else an InputError naming both."""
    if value is None or value in allowed:
        return value
    raise InputError(f"{option}: {value!r}; choose one of {', '.join(allowed)}")


def _number(value: Optional[float], option: str, *, unit: str = "", minimum: float | None = None,
            above: float | None = None, maximum: float | None = None) -> Optional[float]:
    """A finite number within bounds (None passes), else an InputError naming the option."""
    if value is None:
        return None
    bounds = []
    if above is not None:
        bounds.append(f"> {above:g}")
    if minimum is not None:
        bounds.append(f">= {minimum:g}")
    if maximum is not None:
        bounds.append(f"<= {maximum:g}")
    want = "a finite number" + (" " + " and ".join(bounds) if bounds else "") + (f" {unit}" if unit else "")
    if not math.isfinite(value) or (above is not None and not value > above) or \
            (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise InputError(f"{option}: {value:g}; must be {want}")
    return value


def _whole(value: Optional[int], option: str, minimum: int, maximum: int) -> Optional[int]:
    """A whole number in [minimum, maximum] (None passes)."""
    if value is None:
        return None
    if not (minimum <= value <= maximum):
        raise InputError(f"{option}: {value}; must be a whole number from {minimum:,} to {maximum:,}")
    return value


def _seed(value: Optional[int], option: str = "--seed") -> Optional[int]:
    if value is None:
        return None
    if not (0 <= value <= SEED_MAX):
        raise InputError(f"{option}: {value}; must be a whole number from 0 to 2^63 - 1 ({SEED_MAX})")
    return value


def _formats(text: str, allowed=("nc", "csv", "mat")) -> tuple:
    """``--formats nc,csv``: at least one, each known, duplicates dropped."""
    return format_list(text, allowed, "--formats")


FIGURES_HELP = "Figure formats: png, pdf or both (png,pdf); none draws no figure (data files only)."


def _figure_formats(text: str, allowed=FIGURE_FORMATS) -> tuple:
    """``--figures png,pdf`` -> ("png", "pdf"); ``--figures none`` -> () (nothing drawn)."""
    return figure_formats(text or "", "--figures", allowed)


def _wrote_figures(stems, fmts) -> str:
    """``velocities/pose/thrust.{png,pdf}`` for the command's last line ('' when none)."""
    if not fmts or not stems:
        return ""
    ext = fmts[0] if len(fmts) == 1 else "{" + ",".join(fmts) + "}"
    return "/".join(stems) + "." + ext


def _existing_file(path: Optional[Path], option: str) -> Optional[Path]:
    if path is None:
        return None
    if not Path(path).exists():
        raise InputError(f"{option}: {path} does not exist")
    if Path(path).is_dir():
        raise InputError(f"{option}: {path} is a folder; give a file")
    return path


# ------------------------------------------------------------------------------ output folders
OVERWRITE_HELP = ("Use --out even if it holds files rovlab did not write or another command's result: "
                  "rovlab's files there are replaced, every other file is kept (moved into the new result).")


@dataclass
class RunState:
    """What `rovlab.cli.main` needs to know about the running command when it is interrupted."""

    out: Optional[Path] = None
    policy: object = None
    #: the result is in place (an interrupt now loses nothing: exit 0)
    complete: bool = False
    #: the line an interrupt prints instead of the generic one (a sweep: how many cases are saved)
    interrupt_note: Optional[str] = None
    #: a first SIGINT / SIGTERM has arrived (whatever the command raises from now on is its end)
    interrupted: bool = False
    notes: list = field(default_factory=list)

    @property
    def result_complete(self) -> bool:
        return self.complete or bool(getattr(self.policy, "complete", False))


#: reset by `rovlab.cli.main` for each command
RUN = RunState()


def _note(text: str) -> None:
    err_console.print(f"note: {text}", markup=False, highlight=False)


@contextlib.contextmanager
def output_folder(out: Path, kind: str, overwrite: bool) -> Iterator[object]:
    """Check ``--out`` before the work (`rovlab._io.check_output_directory`) and set the policy
    the library's writers of this folder follow (kind, ``--overwrite``); yields the policy.

    The folder's lock (`rovlab._io.output_lock`) is held from the check to the end of the block,
    so a second command on the same ``--out`` is refused at once, naming this one's pid."""
    from rovlab._io import check_output_directory, output_policy

    RUN.out = Path(out)
    with output_policy(out, kind=kind, overwrite=overwrite, hint="pass --overwrite", report=_note) as pol, \
            contextlib.ExitStack() as held:
        RUN.policy = pol
        check_output_directory(out, hold=held)
        yield pol

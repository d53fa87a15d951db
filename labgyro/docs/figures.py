"""Every figure and screenshot of the manuals, made from the current code: ``labgyro docs figures``.

A :class:`Recipe` makes one or more figures, each named ``<name>`` and written as
``manuals/figures/<name>.png`` (a stable name, no time in it), so a manual refers to
``figures/<name>.png`` and ``labgyro docs check`` can tell a made figure from a hand-made
one. The recipes:

- one per protocol of :data:`protocols.registry.PROTOCOLS` that draws figures: the
  protocol is run on the simulated rig (default configuration, as fast as possible) and
  each figure it writes, ``<run file>-<figure>.png``, becomes ``<protocol>-<figure>``;
  its parameters are in :data:`PROTOCOL_RECIPES` (``full`` for the committed manuals,
  ``quick`` the smallest that still draw every figure);
- ``simulate`` and ``stability-*``: the commands' PNGs (Figures 4.1-4.5 and 4.6), run in
  process through :func:`labgyro.cli.main`;
- ``gui-main`` and ``gui-<view>``: screenshots of the operator GUI (``labgyro gui
  --screenshot FILE [--view NAME]``), each in a subprocess of its own (a fresh Qt
  application) with ``QT_QPA_PLATFORM=offscreen``; skipped with a warning when ``labgyro
  gui`` is not registered, or when it refuses a view as a usage error.

Each recipe runs in a temporary folder; its PNGs are copied to the output folder only
once it has made every figure it declares (a protocol that starts drawing a new figure
fails its recipe until the figure is declared here).
"""

import argparse
import contextlib
import io
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from labgyro.errors import InputError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: Longest a GUI screenshot subprocess may take, s.
GUI_TIMEOUT_S = 300.0


class RecipeError(RuntimeError):
    """A recipe could not make its figures (one line: what failed)."""


class RecipeSkipped(Exception):
    """A recipe that does not apply here (e.g. the GUI is not registered); the reason."""


@dataclass(frozen=True)
class Recipe:
    """A named way of making figures.

    Attributes:
        name: the recipe's name (``--only NAME``).
        figures: the figure names it makes, each written as ``<name>.png``.
        description: one line: what the figures show.
        make: ``make(folder, quick)`` makes the figures in the empty temporary ``folder``
            and returns the PNG written for each figure name; ``quick`` asks for the
            smallest parameters.
    """

    name: str
    figures: tuple[str, ...]
    description: str
    make: Callable[[Path, bool], dict[str, Path]] = field(repr=False)


@dataclass(frozen=True)
class ProtocolRecipe:
    """The parameters a protocol's figures are made with, and the figures it draws."""

    figures: tuple[str, ...]
    full: dict[str, str] = field(default_factory=dict)
    quick: dict[str, str] = field(default_factory=dict)


#: Protocol name -> its figures and parameters (text, as after ``--param``). ``full`` is
#: representative and runs in seconds (mass-mismatch: three locations, two masses, about
#: 35 s); ``quick`` is the smallest run that draws the same figures (the masses name the
#: mass-mismatch figures, so both use the same masses). A protocol that draws nothing has
#: no figures and no recipe.
PROTOCOL_RECIPES: dict[str, ProtocolRecipe] = {
    "frequency-sweep": ProtocolRecipe(
        ("sweep",),
        quick={"rates": "0,180", "sweep_time": "40", "tail": "4", "settle": "2"},
    ),
    "ring-down": ProtocolRecipe(
        ("decay", "sweep"),
        full={"sweep_span": "0.6", "mass": "2.5", "mass_angle": "22.5", "frequency": "10.198"},
        quick={
            "sweep_span": "0.6",
            "sweep_time": "30",
            "mass": "2.5",
            "mass_angle": "22.5",
            "frequency": "10.198",
            "drive_time": "10",
            "record": "10",
        },
    ),
    "stability-study": ProtocolRecipe(
        ("thresholds", "paths"),
        full={"zetas": "0.01,0.03,0.05,0.08,0.13"},
        quick={"zetas": "0.03,0.13", "path_steps": "3000", "path_time": "0.2ms"},
    ),
    "noise-sigma": ProtocolRecipe(("sigma",), quick={"rates": "0,180,360", "settle": "5"}),
    "table-startup": ProtocolRecipe(("startup",), quick={"jog_hold": "0"}),
    "shutdown": ProtocolRecipe(()),
    "rate-output": ProtocolRecipe(
        ("staircase", "allan"), quick={"step_time": "5", "stationary": "120", "settle": "5"}
    ),
    "resonance-tracking": ProtocolRecipe(
        ("rates", "loop"),
        full={"drive_frequency": "10.5"},
        quick={"rates": "0,180", "hold_updates": "5"},
    ),
    "rate-linearity": ProtocolRecipe(
        ("linearity",), quick={"rates": "0,100,200,300,400,500", "record": "2", "settle": "5"}
    ),
    "mass-mismatch": ProtocolRecipe(
        ("curves-2.5pct", "curves-10pct", "resonance"),
        full={"locations": "1,2,3", "masses": "2.5,10"},
        quick={
            "locations": "1,3",
            "masses": "2.5,10",
            "start": "10.0",
            "stop": "10.6",
            "step": "0.05",
            "fine_step": "0",
            "record": "2",
        },
    ),
}

#: Views ``labgyro gui --screenshot`` is asked for besides the main window and each
#: protocol's result view: the panels, and the main window at a lab PC's screen sizes.
GUI_PANEL_VIEWS = (
    "checklist",
    "replay",
    "stop-latched",
    "start-here",
    "main-1280x720",
    "main-1366x768",
    "main-1920x1080",
)


def _protocol_recipe(name: str, recipe: ProtocolRecipe) -> Recipe:
    def make(folder: Path, quick: bool) -> dict[str, Path]:
        from labgyro.gui.figures import save_figure
        from labgyro.rig import build_rig
        from labgyro.storage.schema import RunStatus
        from protocols.base import run_protocol
        from protocols.registry import PROTOCOLS

        with build_rig() as rig:
            outcome = run_protocol(
                PROTOCOLS[name],
                rig,
                dict(recipe.quick if quick else recipe.full),
                directory=folder,
                save_figure=save_figure,
            )
        if outcome.status is not RunStatus.COMPLETE or outcome.error is not None:
            raise RecipeError(f"the {name} run ended {outcome.status.value}: {outcome.reason}")
        prefix = f"{outcome.run_file.stem}-"
        return {f"{name}-{path.stem.removeprefix(prefix)}": path for path in outcome.figures}

    return Recipe(
        name,
        tuple(f"{name}-{figure}" for figure in recipe.figures),
        f"the {name} protocol's figures, run on the simulated rig",
        make,
    )


def _command_recipe(
    name: str, description: str, full: Sequence[str], quick: Sequence[str]
) -> Recipe:
    """A ``labgyro`` command (with ``--out FOLDER``) that writes one PNG: figure ``name``."""

    def make(folder: Path, quick_run: bool) -> dict[str, Path]:
        from labgyro import cli

        out = folder / "out"
        arguments = [*(quick if quick_run else full), "--out", str(out)]
        status, _, errors = _in_process(cli.main, arguments)
        if status != 0:
            raise RecipeError(f"labgyro {' '.join(arguments)}: exit {status}: {_last(errors)}")
        written = sorted(out.glob("*.png"))
        if len(written) != 1:
            raise RecipeError(f"labgyro {arguments[0]} wrote {len(written)} PNG files, not one")
        return {name: written[0]}

    return Recipe(name, (name,), description, make)


def gui_available() -> bool:
    """Whether ``labgyro gui`` is registered (the GUI screenshots need it)."""
    from labgyro import cli

    parser = cli.build_parser()
    return any(
        "gui" in action.choices
        for action in parser._actions  # argparse lists the subcommands only here
        if isinstance(action, argparse._SubParsersAction)
    )


def _gui_recipe(view: str | None) -> Recipe:
    name = f"gui-{view or 'main'}"

    def make(folder: Path, quick: bool) -> dict[str, Path]:
        if not gui_available():
            raise RecipeSkipped("`labgyro gui` is not registered")
        path = folder / f"{name}.png"
        # run files in ./runs of the folder: the views show "runs/<run file>", no temp path
        arguments = ["gui", "--screenshot", path.name, "--output", "runs"]
        if view is not None:
            arguments += ["--view", view]
            if not quick:  # the run the protocol's own figures are made from
                arguments += [f"--param={item}" for item in _full_parameters(view)]
        if quick and (view is None or view.startswith("main-")):
            arguments += ["--settle", "1"]
        environment = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
        try:
            finished = subprocess.run(
                [sys.executable, "-m", "labgyro", *arguments],
                cwd=folder,
                env=environment,
                capture_output=True,
                text=True,
                timeout=GUI_TIMEOUT_S,
            )
        except subprocess.TimeoutExpired:
            raise RecipeError(f"labgyro gui took more than {GUI_TIMEOUT_S:g} s") from None
        if finished.returncode == 2:  # a usage error: this GUI has no such view
            raise RecipeSkipped(f"labgyro gui refused --view {view}: {_last(finished.stderr)}")
        if finished.returncode != 0:
            raise RecipeError(
                f"labgyro {' '.join(arguments)}: exit {finished.returncode}: "
                f"{_last(finished.stderr)}"
            )
        return {name: path}

    shown = "the main window on the simulated rig" if view is None else f"the {view} view"
    if view is not None and view.startswith("main-"):
        shown = f"the main window on the simulated rig at {view.removeprefix('main-')} pixels"
    return Recipe(name, (name,), f"screenshot of the operator GUI: {shown}", make)


def _full_parameters(view: str) -> list[str]:
    """``NAME=VALUE`` for every parameter of the protocol ``view`` as its recipe runs it
    (none for a view that is not a protocol's: the GUI then runs its own short run)."""
    from protocols.registry import PROTOCOLS

    protocol = PROTOCOLS.get(view)
    if protocol is None or view not in PROTOCOL_RECIPES:
        return []
    values = protocol.resolve(PROTOCOL_RECIPES[view].full)
    given = []
    for parameter in protocol.parameters:
        text = parameter.format(values[parameter.name])
        try:
            protocol.resolve({parameter.name: text})
        except InputError as error:  # not readable back from text (as --param gives it)
            if values[parameter.name] != parameter.default:
                raise RecipeError(f"--param {parameter.name}={text}: {error}") from None
            continue  # at its default: the GUI's run has it too
        given.append(f"{parameter.name}={text}")
    return given


def _recipes() -> dict[str, Recipe]:
    from protocols.registry import PROTOCOLS

    recipes = [
        _protocol_recipe(name, recipe)
        for name, recipe in PROTOCOL_RECIPES.items()
        if name in PROTOCOLS and recipe.figures
    ]
    recipes += [
        _command_recipe(
            "simulate",
            "Figures 4.1-4.5: q2 and its envelope by Euler, Milstein and exponential (B.2)",
            ["simulate"],
            ["simulate", "--steps", "30000"],
        ),
        _command_recipe(
            "stability-ms",
            "Figure 4.6: the stability boundary, exact mean square and the thesis's scheme",
            ["stability", "--criterion", "exact-ms,scheme-ms"],
            ["stability", "--criterion", "exact-ms,scheme-ms", "--zeta", "0.03,0.08,0.13"],
        ),
        _command_recipe(
            "stability-thesis",
            "Figure 4.6 by the thesis's own procedure at the damping ratios of Table 4.1",
            ["stability", "--criterion", "thesis", "--zeta", "0.03,0.08,0.13"],
            ["stability", "--criterion", "thesis", "--zeta", "0.13"],
        ),
    ]
    recipes.append(_gui_recipe(None))
    recipes += [_gui_recipe(view) for view in (*PROTOCOLS, *GUI_PANEL_VIEWS)]
    return {recipe.name: recipe for recipe in recipes}


#: Every recipe by name, in the order they run.
RECIPES: dict[str, Recipe] = _recipes()

#: Every figure name a recipe makes -> its recipe.
FIGURES: dict[str, Recipe] = {
    figure: recipe for recipe in RECIPES.values() for figure in recipe.figures
}


def protocols_without_recipe() -> list[str]:
    """Protocols of the registry that :data:`PROTOCOL_RECIPES` does not list (to add)."""
    from protocols.registry import PROTOCOLS

    return [name for name in PROTOCOLS if name not in PROTOCOL_RECIPES]


def select(names: Iterable[str] | None) -> list[Recipe]:
    """The recipes ``names`` asks for (recipe or figure names; None: every recipe), in order."""
    if names is None:
        return list(RECIPES.values())
    wanted = set()
    for name in names:
        if name in RECIPES:
            wanted.add(name)
        elif name in FIGURES:
            wanted.add(FIGURES[name].name)
        else:
            raise InputError(
                f"--only: no recipe or figure {name!r}; recipes: {', '.join(RECIPES)} "
                "(see `labgyro docs figures --list`)"
            )
    return [recipe for recipe in RECIPES.values() if recipe.name in wanted]


@dataclass(frozen=True)
class Written:
    """A figure written: its name, recipe, file, size in bytes and pixels."""

    name: str
    recipe: str
    path: Path
    bytes: int
    width: int
    height: int

    def document(self) -> dict[str, Any]:
        """As JSON."""
        return {
            "name": self.name,
            "recipe": self.recipe,
            "path": str(self.path),
            "bytes": self.bytes,
            "width_px": self.width,
            "height_px": self.height,
        }


@dataclass
class Report:
    """What a run of the recipes did."""

    written: list[Written] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)


def png_size(path: Path) -> tuple[int, int]:
    """Width and height of the PNG ``path``, pixels; RecipeError when it is not a PNG."""
    with open(path, "rb") as file:
        head = file.read(24)
    if len(head) < 24 or head[:8] != PNG_SIGNATURE or head[12:16] != b"IHDR":
        raise RecipeError(f"{path} is not a PNG image")
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def make_figures(
    recipes: Sequence[Recipe],
    out: Path,
    *,
    quick: bool = False,
    on_written: Callable[[Written], None] | None = None,
    on_skipped: Callable[[str, str], None] | None = None,
    on_failed: Callable[[str, str], None] | None = None,
) -> Report:
    """Run ``recipes`` and copy their figures to ``out/<figure>.png``.

    A recipe that fails (or makes other figures than it declares) is reported and the
    others still run; its old figures in ``out`` are left as they were.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    report = Report()
    for recipe in recipes:
        started = time.perf_counter()
        try:
            with tempfile.TemporaryDirectory(prefix=f"labgyro-docs-{recipe.name}-") as folder:
                made = _checked(recipe, recipe.make(Path(folder), quick))
                for name, source in made.items():
                    written = _install(recipe, name, source, out)
                    report.written.append(written)
                    if on_written is not None:
                        on_written(written)
        except RecipeSkipped as skipped:
            report.skipped[recipe.name] = str(skipped)
            if on_skipped is not None:
                on_skipped(recipe.name, str(skipped))
        except Exception as error:  # one line per failed recipe, the others still run
            reason = str(error) if isinstance(error, RecipeError) else _one_line(error)
            report.failed[recipe.name] = reason
            if on_failed is not None:
                on_failed(recipe.name, reason)
        report.seconds[recipe.name] = time.perf_counter() - started
    return report


def _checked(recipe: Recipe, made: dict[str, Path]) -> dict[str, Path]:
    extra = sorted(set(made) - set(recipe.figures))
    missing = [name for name in recipe.figures if name not in made]
    if extra:
        raise RecipeError(
            f"made figures it does not declare: {', '.join(extra)} (declare them in "
            "labgyro/docs/figures.py so that `labgyro docs check` knows them)"
        )
    if missing:
        raise RecipeError(f"did not make {', '.join(missing)}")
    for path in made.values():
        png_size(path)
    return {name: made[name] for name in recipe.figures}


def _install(recipe: Recipe, name: str, source: Path, out: Path) -> Written:
    target = out / f"{name}.png"
    partial = target.with_name(f".{target.name}.partial")
    shutil.copyfile(source, partial)
    partial.replace(target)
    width, height = png_size(target)
    return Written(name, recipe.name, target, target.stat().st_size, width, height)


def _in_process(function: Callable[[list[str]], int], arguments: list[str]) -> tuple[int, str, str]:
    """``function(arguments)`` with its stdout and stderr captured: status, out, err."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = function(arguments)
    return status, out.getvalue(), err.getvalue()


def _last(text: str) -> str:
    """The last meaningful line of a command's stderr (Qt's offscreen notices left out)."""
    lines = [
        line.strip()
        for line in text.splitlines()
        if line.strip() and "does not support propagateSizeHints" not in line
    ]
    return lines[-1] if lines else "(no message)"


def _one_line(error: BaseException) -> str:
    return f"{type(error).__name__}: {' '.join(str(error).split())}"

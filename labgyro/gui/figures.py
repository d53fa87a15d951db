"""Figures as PNG files, drawn with pyqtgraph; works without a display (Qt offscreen).

A figure is a column of panels; a panel is a list of curves with a title and axis
labels carrying their units.
"""

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Colours of the integrators, as in the thesis's figures (Milstein red, Euler blue).
SCHEME_COLOURS = {"euler": (31, 90, 200), "milstein": (210, 30, 30), "exponential": (0, 0, 0)}


@dataclass(frozen=True)
class Curve:
    """y against x, with a legend label and an RGB colour; ``symbol`` draws points, no line.

    ``symbol`` is a pyqtgraph symbol name: ``o`` circle, ``x`` cross, ``s`` square, ...
    """

    x: np.ndarray
    y: np.ndarray
    label: str
    colour: tuple[int, int, int] = (0, 0, 0)
    symbol: str | None = None


@dataclass(frozen=True)
class Panel:
    """One plot: curves, title, axis names and units, and whether y is logarithmic."""

    curves: Sequence[Curve]
    title: str
    x_label: str
    x_unit: str
    y_label: str
    y_unit: str = ""
    log_y: bool = False
    notes: Sequence[str] = field(default_factory=tuple)


def save_figure(
    path: Path, panels: Sequence[Panel], *, size: tuple[int, int] = (1100, 420)
) -> Path:
    """Draw ``panels`` one above the other and save them as a PNG at ``path``; return the path."""
    application = _application()
    import pyqtgraph as pg

    pg.setConfigOptions(background="w", foreground="k", antialias=True)
    widget = pg.GraphicsLayoutWidget()
    widget.resize(size[0], size[1] * len(panels))
    try:
        for row, panel in enumerate(panels):
            plot = widget.addPlot(row=row, col=0, title=panel.title)
            plot.addLegend(labelTextSize="10pt", offset=(-10, 10))
            plot.showGrid(x=True, y=True, alpha=0.2)
            for side, label, unit in (
                ("bottom", panel.x_label, panel.x_unit),
                ("left", panel.y_label, panel.y_unit),
            ):
                plot.setLabel(side, label, units=unit or None)
                plot.getAxis(side).enableAutoSIPrefix(bool(unit))
            plot.setLogMode(y=panel.log_y)
            for curve in panel.curves:
                x, y = _drawable(curve, panel.log_y)
                if curve.symbol is None:
                    plot.plot(x, y, pen=pg.mkPen(curve.colour, width=1.5), name=curve.label)
                else:
                    plot.plot(
                        x,
                        y,
                        pen=None,
                        symbol=curve.symbol,
                        symbolSize=9,
                        symbolPen=pg.mkPen(curve.colour, width=1.5),
                        symbolBrush=None,
                        name=curve.label,
                    )
            if panel.notes:
                notes = " &middot; ".join(panel.notes)
                plot.setTitle(f"{panel.title}<br><span style='font-size:9pt'>{notes}</span>")
        path = Path(path)
        if not widget.grab().save(str(path)):
            raise OSError(f"could not write the figure {path}")
    finally:
        widget.close()
        widget.deleteLater()
        application.processEvents()
    return path


def _drawable(curve: Curve, log_y: bool) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.asarray(curve.x, dtype=float), np.asarray(curve.y, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    if log_y:
        keep &= y > 0
    return x[keep], y[keep]


def _application():
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from PySide6 import QtWidgets

    return QtWidgets.QApplication.instance() or QtWidgets.QApplication([])

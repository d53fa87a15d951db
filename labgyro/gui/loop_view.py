"""The live view of a resonance-tracking loop: frequency, phase error, amplitude and lock.

A protocol's ``loop`` records (:meth:`protocols.session.Session.log_record`, one per
update of :mod:`protocols.tracking_loop`) reach the run's ``RunControl.on_record`` on the
protocol's thread; :func:`labgyro.gui.loop_updates.forward` queues each as a
``LoopUpdate`` for the GUI thread, which hands it to :meth:`LoopView.add`. The view
draws three plots against rig time (the drive and the natural-frequency estimate, the
phase error with the lock band, the anti-nodal amplitude against its set point) and a
line saying the lock state, the rate and the last command. A record earlier than the
last one drawn starts a new run: the plots are cleared. It holds the newest
:data:`HISTORY` updates.

The window's hook (labgyro/gui/window.py, labgyro/gui/worker.py) is a tab, one case of
its report dispatch and the worker's ``on_record``.
"""

import math
from collections import deque
from typing import Any

import numpy as np
import pyqtgraph as pg
from PySide6 import QtWidgets

#: Updates kept (one a second by default: about an hour).
HISTORY = 4000
#: Colours: the drive, the natural-frequency estimate, locked updates, the lock band.
DRIVE, ESTIMATE, LOCKED, BAND = (31, 90, 200), (210, 30, 30), (20, 140, 60), (150, 150, 150)
#: How the state line colours each lock state.
STATE_COLOURS = {"locked": "#148c3c", "acquiring": "#c87800", "lost": "#d21e1e"}


class LoopView(QtWidgets.QWidget):
    """Three plots of a loop's updates and its state line; :meth:`add` each update."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.updates: deque[dict[str, Any]] = deque(maxlen=HISTORY)
        self.state = QtWidgets.QLabel("no loop running")
        self.graphics = pg.GraphicsLayoutWidget()
        self.graphics.setMinimumHeight(260)
        layout = QtWidgets.QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        layout.addWidget(self.state)
        layout.addWidget(self.graphics, 1)
        self.plots = {}
        for row, (name, label, unit) in enumerate(
            (
                ("frequency", "frequency", "Hz"),
                ("phase", "phase error", "deg"),
                ("amplitude", "amplitude - set point", "%"),
            )
        ):
            plot = self.graphics.addPlot(row=row, col=0)
            plot.showGrid(x=True, y=True, alpha=0.2)
            plot.setLabel("left", label, units=unit)
            plot.addLegend(offset=(10, 5), labelTextSize="9pt", brush=(255, 255, 255, 210))
            if row:
                plot.setXLink(self.plots["frequency"])
            self.plots[name] = plot
        self.plots["amplitude"].setLabel("bottom", "rig time", units="s")
        self.curves = {
            "drive": self.plots["frequency"].plot(pen=pg.mkPen(DRIVE, width=1.5), name="drive"),
            "estimate": self.plots["frequency"].plot(
                pen=pg.mkPen(ESTIMATE, width=1), name="natural frequency (estimate)"
            ),
            "phase": self.plots["phase"].plot(pen=pg.mkPen(DRIVE, width=1.5), name="phase error"),
            "locked": self.plots["phase"].plot(
                pen=None, symbol="o", symbolSize=5, symbolBrush=LOCKED, name="locked"
            ),
            "band": self.plots["phase"].plot(pen=pg.mkPen(BAND, width=1), name="lock band"),
            "amplitude": self.plots["amplitude"].plot(
                pen=pg.mkPen(DRIVE, width=1.5), name="anti-nodal amplitude"
            ),
        }

    def add(self, update: dict[str, Any]) -> None:
        """Draw one loop update (a new run's first clears the plots)."""
        if self.updates and update["t_s"] < self.updates[-1]["t_s"]:
            self.updates.clear()
        self.updates.append(update)
        self._draw()

    def series(self, key: str) -> np.ndarray:
        """The held updates' ``key`` values (for tests and the drawing)."""
        return np.array([u[key] for u in self.updates], dtype=float)

    def _draw(self) -> None:
        t = self.series("t_s")
        errors = np.degrees(self.series("phase_error_rad"))
        locked = np.array([u["state"] == "locked" for u in self.updates], dtype=bool)
        self.curves["drive"].setData(t, self.series("frequency_hz"))
        self.curves["estimate"].setData(t, self.series("natural_frequency_hz"))
        self.curves["phase"].setData(t, errors)
        self.curves["locked"].setData(t[locked], errors[locked])
        self.curves["amplitude"].setData(t, 100.0 * self.series("amplitude_relative_error"))
        last = self.updates[-1]
        band = last.get("lock_band_rad")
        if band is not None:
            edge = math.degrees(band)
            self.curves["band"].setData(
                [t[0], t[-1], np.nan, t[0], t[-1]], [edge, edge, np.nan, -edge, -edge],
                connect="finite",
            )  # fmt: skip
        colour = STATE_COLOURS.get(last["state"], "#000000")
        self.state.setText(
            f"<b style='color:{colour}'>{last['state'].upper()}</b> at "
            f"{math.degrees(last['rate']):g} deg/s, {last['t_s']:.0f} s: drive "
            f"{last['frequency_hz']:.6f} Hz, phase error "
            f"{math.degrees(last['phase_error_rad']):+.3f} deg, amplitude "
            f"{100 * last['amplitude_relative_error']:+.2f} %; sent "
            f"{last['command_frequency_hz']:.6f} Hz, {last['command_amplitude_vpp']:.4g} Vpp"
        )

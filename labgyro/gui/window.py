"""The operator's main window: STOP, instruments, manual control, live scope, protocols, results.

The same window serves the simulated rig (the default), the hardware rig and a replayed
run file. Layout: the STOP button and its banner (:class:`~labgyro.gui.banner.StopBanner`)
on top, always in view; the instruments' state and the table, generator and shaker
controls on the left, in a scroll area; the live scope, the result view, the replay and
the Appendix C checklists in tabs in the middle; the protocol panel on the right; the
log below; the rig and the run file in the status bar. The side panels and the log are
in splitters, collapsible by dragging or from the View menu, so the window works from
1280x720 (:data:`SMALLEST_SCREEN`) up. Help > Start here (and, the first time on a
hardware rig, by itself) says where to begin.

Threads: the GUI thread only draws. A :class:`~labgyro.gui.worker.RigWorker` owns the
instruments; its reports (and the replay's, and background loads of run files) are
drained by a 30 Hz timer. STOP (:data:`STOP_KEYS`, from any widget) goes through
:class:`~labgyro.gui.stop.StopControl`, never behind the worker, and latches: the banner
says so, and what moves or energises anything is refused until the operator presses
**Release STOP** beside it (:meth:`MainWindow.release_stop`). Pause/Resume
(:data:`~labgyro.gui.protocol_panel.PAUSE_KEY`) holds the run through the worker.
Closing the window aborts a run, commands the safe state, waits for the worker and
closes the rig.
"""

import concurrent.futures
import html
import queue
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from PySide6 import QtCore, QtGui, QtWidgets

from labgyro.errors import InputError
from labgyro.gui.app import WINDOW_SIZE
from labgyro.gui.banner import StopBanner
from labgyro.gui.checklist import ChecklistPanel
from labgyro.gui.controls import GeneratorPanel, ShakerPanel, TablePanel
from labgyro.gui.dialogs import PromptDialog
from labgyro.gui.figures import save_figure
from labgyro.gui.instruments import InstrumentsPanel
from labgyro.gui.log_panel import LogPanel
from labgyro.gui.loop_updates import LoopUpdate
from labgyro.gui.loop_view import LoopView
from labgyro.gui.messages import (
    CommandDone,
    CommandFailed,
    CommandRefused,
    ManualCommand,
    NoteLost,
    NoteStored,
    PromptAsked,
    Report,
    RigState,
    RunFileCreated,
    RunFileLoaded,
    RunFinished,
    RunNote,
    RunProgress,
    RunRefused,
    RunStarted,
    SafeStateReached,
    ScopeBlock,
    Unsafe,
    WorkerEnded,
    WorkerError,
)
from labgyro.gui.operator import GuiOperator
from labgyro.gui.protocol_panel import PAUSE_KEY, ProtocolPanel
from labgyro.gui.replay_panel import ReplayPanel
from labgyro.gui.result_view import ResultView
from labgyro.gui.scope import ScopeWidget, resolution
from labgyro.gui.start_here import StartHereDialog, first_start
from labgyro.gui.stop import StopControl
from labgyro.gui.stored_run import StoredRun, load_run
from labgyro.gui.style import RELEASE_STYLE, STOP_STYLE
from labgyro.gui.worker import RigWorker
from labgyro.operator import Prompt
from labgyro.rig import Rig, build_rig
from labgyro.rig_config import RigConfig
from labgyro.storage.schema import RunStatus
from protocols.base import Protocol, RunOutcome

#: The keys bound to STOP, whatever widget has the focus (in a prompt dialog, Esc is STOP too).
STOP_KEYS = ("Esc", "Pause")
#: Drain and redraw interval, ms (about 30 frames a second).
FRAME_MS = 33
#: Tabs of the middle area.
TABS = ("Live scope", "Results", "Replay", "Checklists")
#: The smallest screen the window is laid out for, pixels: everything fits at this size.
SMALLEST_SCREEN = (1280, 720)


class MainWindow(QtWidgets.QMainWindow):
    """The main window (see module docstring).

    Args:
        config: the rig to build (None with ``replay``).
        replay: a run file to replay instead of a rig.
        directory: folder of the run files (default: the rig configuration's).
        auto_answer: answers every operator prompt without a dialog (tests, screenshots).
        history_s: seconds the scopes keep.
        protocols: the protocols offered (default: the registry).
        start_here: open the "start here" panel now (True), never (False), or the first
            time on a hardware rig (None, remembered in the user's Qt settings).

    Raises InputError for a simulated rig that is not paced (``simulation.speed`` 0: the
    live view would run its world as fast as the computer can).
    """

    def __init__(
        self,
        config: RigConfig | None = None,
        *,
        replay: Path | None = None,
        directory: Path | None = None,
        auto_answer: Callable[[Prompt], bool] | None = None,
        history_s: float = 600.0,
        protocols: dict[str, Protocol] | None = None,
        start_here: bool | None = None,
    ) -> None:
        super().__init__()
        if protocols is None:
            from protocols.registry import PROTOCOLS as protocols
        self.protocols = protocols
        self.reports: queue.SimpleQueue = queue.SimpleQueue()
        self.operator = GuiOperator(self.reports, auto_answer)
        self.rig: Rig | None = None
        self.worker: RigWorker | None = None
        self.stop_control: StopControl | None = None
        self.config = config
        self.replay_file = Path(replay) if replay is not None else None
        self.last_outcome: RunOutcome | None = None
        self.last_safe_state: tuple[BaseException | None, float] | None = None
        self.unsafe = False  # the last safe state failed: Release STOP asks to acknowledge it
        self.run_file: Path | None = None
        self.prompt_dialogs: list[PromptDialog] = []
        self.stored: StoredRun | None = None
        self._closed = False
        self._shared = False  # the width is shared between the panels on the first show
        self._tasks = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="labgyro load")
        if self.replay_file is None:
            if config is None:  # the simulated rig in real time
                from labgyro.gui.app import GuiOptions, gui_config

                config = self.config = gui_config(GuiOptions())
            if config.simulated and not config.simulation.speed > 0.0:
                raise InputError(
                    f"rig configuration {config.source}: the GUI runs the simulated rig in real "
                    "time times simulation.speed, which must be > 0"
                )
            self.rig = build_rig(config, operator=self.operator)
            directory = Path(directory if directory is not None else config.data_directory)
            self.worker = RigWorker(
                self.rig, self.reports, directory=directory, operator=self.operator
            )
            self.stop_control = StopControl(self.rig, self.worker, self.reports)
        self.directory = directory
        self._build(history_s)
        self._log_plugin_errors()
        self.timer = QtCore.QTimer(self)
        self.timer.setInterval(FRAME_MS)
        self.timer.timeout.connect(self.drain)
        self.timer.start()
        if self.worker is not None:
            self.instruments.show_instruments(self.worker.instruments)
            self.worker.start()
            self.log.add(f"rig {config.name!r} ({config.backend}) from {config.source}", "run")
        else:
            self.open_run_file(self.replay_file)
        self.start_here_dialog: StartHereDialog | None = None
        hardware = config is not None and not config.simulated  # a rig file's instruments
        if start_here or (start_here is None and first_start(hardware)):
            QtCore.QTimer.singleShot(0, self.show_start_here)

    # -- building ------------------------------------------------------------------------

    def _build(self, history_s: float) -> None:
        live = self.rig is not None
        config = self.config
        if live:
            speed = config.simulation.speed if config.simulated else 0
            pace = f", {speed:g} x real time" if config.simulated else ""
            mode = f"{config.backend} rig: {config.name}{pace}"
        else:
            mode = f"replay of {self.replay_file.name}"
        self.setWindowTitle(f"labgyro: {mode}")

        self.stop_button = QtWidgets.QPushButton("STOP")
        self.stop_button.setStyleSheet(STOP_STYLE)
        self.stop_button.setMinimumSize(180, 56)
        self.stop_button.setFocusPolicy(QtCore.Qt.FocusPolicy.NoFocus)
        self.stop_button.setToolTip(
            f"abort any run and put the rig in its safe state now ({' or '.join(STOP_KEYS)})"
        )
        self.stop_button.clicked.connect(self.stop)
        self.stop_shortcuts = []
        for key in STOP_KEYS:
            shortcut = QtGui.QShortcut(QtGui.QKeySequence(key), self)
            shortcut.setContext(QtCore.Qt.ShortcutContext.ApplicationShortcut)
            shortcut.activated.connect(self.stop)
            self.stop_shortcuts.append(shortcut)
        self.banner = StopBanner(" or ".join(STOP_KEYS))
        if not live:
            self.banner.setText(f"STOP ({' or '.join(STOP_KEYS)}): pauses the replay")
        self.release_button = QtWidgets.QPushButton("Release STOP")
        self.release_button.setStyleSheet(RELEASE_STYLE)
        self.release_button.setMinimumHeight(56)
        self.release_button.setFocusPolicy(QtCore.Qt.FocusPolicy.NoFocus)
        self.release_button.setToolTip(
            "accept motion and output commands again (once the rig is safe to move); no key"
        )
        self.release_button.clicked.connect(self.release_stop)
        self.release_button.hide()
        self.mode_label = QtWidgets.QLabel(f"<b>{html.escape(mode)}</b>")
        if not live:
            self.mode_label.setToolTip(str(self.replay_file))
        top = QtWidgets.QHBoxLayout()
        top.addWidget(self.stop_button)
        top.addWidget(self.banner, 1)
        top.addWidget(self.release_button)

        self.instruments = InstrumentsPanel()
        limits = config.limits if config is not None else None
        left = QtWidgets.QWidget()
        left_layout = QtWidgets.QVBoxLayout(left)
        left_layout.setContentsMargins(0, 0, 0, 0)
        left_layout.addWidget(self.instruments)
        self.control_panels: list[QtWidgets.QWidget] = []
        if live:
            model = config.kind  # each panel's title names the model its rig file chose
            self.table_panel = TablePanel(self.command, limits, model("table").title)
            self.generator_panel = GeneratorPanel(self.command, limits, model("generator").title)
            self.shaker_panel = ShakerPanel(self.command, limits, model("shaker").title)
            self.control_panels = [self.table_panel, self.generator_panel, self.shaker_panel]
            for panel in self.control_panels:
                left_layout.addWidget(panel)
        else:
            note = QtWidgets.QLabel("A replayed run: no instruments are connected.")
            note.setWordWrap(True)
            left_layout.addWidget(note)
        left_layout.addStretch(1)
        self.side_panel = left_scroll = QtWidgets.QScrollArea()
        left_scroll.setWidget(left)
        left_scroll.setWidgetResizable(True)
        left_scroll.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        left_scroll.setMinimumWidth(
            left.minimumSizeHint().width() + left_scroll.verticalScrollBar().sizeHint().width()
        )

        self.scope = ScopeWidget(history_s=history_s)
        if live:
            self.scope.set_resolutions({c.name: resolution(c) for c in self.rig.daq.channels})
        self.result_view = ResultView()
        self.replay_panel = ReplayPanel(history_s=history_s)
        self.checklists = ChecklistPanel(self.run_named, tuple(self.protocols))
        self.tabs = QtWidgets.QTabWidget()
        for widget, name in zip(
            (self.scope, self.result_view, self.replay_panel, self.checklists), TABS, strict=True
        ):
            self.tabs.addTab(widget, name)
        self.loop_view = LoopView()  # resonance-tracking's live view (labgyro/gui/loop_view.py)
        self.tabs.addTab(self.loop_view, "Loop")
        if not live:
            self.tabs.setTabEnabled(0, False)
            self.tabs.setCurrentIndex(TABS.index("Replay"))

        self.log = LogPanel()
        self.log.setMinimumHeight(60)
        self.protocol_panel = ProtocolPanel(
            self.protocols,
            config if live else None,
            on_run=self.start_run,
            on_abort=self.abort,
            on_pause=self.pause,
            on_note=self.add_note,
            on_log=self.log.add,
            directory=self.directory,
        )
        self.protocol_panel.setMinimumWidth(300)
        middle = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        middle.addWidget(left_scroll)
        middle.addWidget(self.tabs)
        middle.addWidget(self.protocol_panel)
        middle.setStretchFactor(1, 1)
        middle.setCollapsible(1, False)
        self.middle = middle
        vertical = QtWidgets.QSplitter(QtCore.Qt.Orientation.Vertical)
        vertical.addWidget(middle)
        vertical.addWidget(self.log)
        vertical.setStretchFactor(0, 1)
        vertical.setCollapsible(0, False)
        vertical.setSizes([800, 120])
        central = QtWidgets.QWidget()
        layout = QtWidgets.QVBoxLayout(central)
        layout.setContentsMargins(6, 6, 6, 6)
        layout.addLayout(top)
        layout.addWidget(vertical, 1)
        self.setCentralWidget(central)

        self.state_label = QtWidgets.QLabel("idle" if live else "replay")
        self.run_file_label = QtWidgets.QLabel(
            "run file: none yet" if live else f"run file (replayed): {self.replay_file}"
        )
        self.run_file_label.setTextInteractionFlags(
            QtCore.Qt.TextInteractionFlag.TextSelectableByMouse
        )
        self.statusBar().addWidget(self.state_label)
        self.statusBar().addWidget(self.mode_label)
        self.statusBar().addPermanentWidget(self.run_file_label, 1)
        self.run_file_label.setSizePolicy(
            QtWidgets.QSizePolicy.Policy.Ignored, QtWidgets.QSizePolicy.Policy.Preferred
        )

        menu = self.menuBar().addMenu("&File")
        opening = menu.addAction("&Open run file...")
        opening.setShortcut(QtGui.QKeySequence.StandardKey.Open)
        opening.triggered.connect(self._open_dialog)
        exporting = menu.addAction("&Export result as PNG...")
        exporting.triggered.connect(self.result_view._export_dialog)
        menu.addSeparator()
        quitting = menu.addAction("&Quit")
        quitting.setShortcut(QtGui.QKeySequence.StandardKey.Quit)
        quitting.triggered.connect(self.close)
        view = self.menuBar().addMenu("&View")
        self.view_actions = {}
        for name, widget in (
            ("Instruments and manual control", left_scroll),
            ("Protocol panel", self.protocol_panel),
            ("Log", self.log),
        ):
            action = view.addAction(name)
            action.setCheckable(True)
            action.setChecked(True)
            action.toggled.connect(widget.setVisible)
            self.view_actions[name] = action
        help_menu = self.menuBar().addMenu("&Help")
        start = help_menu.addAction("&Start here")
        start.triggered.connect(self.show_start_here)
        keys = help_menu.addAction("&Keys")
        keys.triggered.connect(self._show_keys)
        self.resize(*WINDOW_SIZE)

    def showEvent(self, event: QtGui.QShowEvent) -> None:
        """On the first show, share the width: each side panel as much as it needs (a
        quarter of the width at most), the tabs the rest."""
        super().showEvent(event)
        if self._shared:
            return
        self._shared = True
        width = self.middle.width()
        left = max(self.side_panel.minimumWidth(), round(0.22 * width))
        right = max(self.protocol_panel.minimumSizeHint().width(), round(0.24 * width))
        self.middle.setSizes([left, max(width - left - right, 0), right])

    def _log_plugin_errors(self) -> None:
        """One warning per protocol or instrument plug-in that could not be loaded."""
        from labgyro.instruments import plugin_errors
        from protocols.registry import PLUGIN_ERRORS

        for error in (*PLUGIN_ERRORS, *plugin_errors()):
            self.log.add(error, "warning")

    # -- commands ------------------------------------------------------------------------

    def command(self, command: ManualCommand) -> bool:
        """Queue a manual command on the worker (refused while a protocol runs)."""
        if self.worker is None:
            self.log.add(f"{command.description}: a replayed run has no instruments", "warning")
            return False
        self.log.add(f"command: {command.description}")
        self._started_something()
        return self.worker.call(command)

    def send(self, description: str, function: Callable[[Any], Any]) -> bool:
        """Queue ``function(rig)``, a command of no single instrument's (a script's, a
        test's), shown as ``description``: :meth:`command` without a role."""
        return self.command(ManualCommand(None, description, function))

    def _started_something(self) -> None:
        """The operator commands something: a NOT SAFE banner of an earlier run, not
        latched, gives way to the rig's state (the log keeps it)."""
        if self.banner.phase == "unsafe" and not self.rig.stop_latched:
            self.banner.idle()

    def start_run(self, protocol: Protocol, given: dict[str, Any], notes: str) -> bool:
        """Run ``protocol`` (already dry-run by the protocol panel) on the worker; refused,
        with the reason in the log and under the form, while STOP is latched."""
        if self.worker is None:
            return False
        refusal = self.worker.run_refusal(protocol)
        if refusal is not None:
            self.log.add(str(refusal), "error")
            self.protocol_panel.show_error(str(refusal))
            return False
        self.log.add(f"run {protocol.name} with {given or 'the defaults'}", "run")
        self._started_something()
        return self.worker.run(protocol, given, notes)

    def add_note(self, text: str) -> bool:
        """An operator note for the run in progress (its event log, timestamped); whether
        the run took it (it is logged once stored)."""
        if self.worker is None or not self.worker.add_note(text):
            self.log.add(f"note not stored: no run is in progress: {text}", "warning")
            return False
        return True

    def pause(self, hold: bool = True) -> bool:
        """Hold the run (``hold``) or resume it; whether a run took it (Pause/Resume)."""
        if self.worker is None:
            return False
        if hold:
            if not self.worker.pause():
                return False
            self.log.add(
                f"pause requested by the operator ({PAUSE_KEY}): the run holds, acquisition "
                "goes on; the step it interrupts runs again from its start on Resume",
                "warning",
            )
            self.state_label.setText(f"{self.worker.busy}: paused")
        else:
            if not self.worker.resume():
                return False
            self.log.add("resume requested by the operator", "warning")
            self.state_label.setText(f"running {self.worker.busy}")
        return True

    def run_named(self, name: str) -> bool:
        """Run protocol ``name`` with its form's values (the checklists' Run buttons)."""
        self.protocol_panel.select(name)
        return self.protocol_panel.start_run()

    def abort(self) -> None:
        """Abort the run (Abort button): it stops at its next step and the rig is made safe."""
        if self.worker is not None:
            self.log.add("abort requested by the operator", "warning")
            self.worker.abort("aborted by the operator (Abort)")

    def stop(self) -> None:
        """STOP: latch the rig, abort whatever runs and command the safe state now (never
        waits). Motion and outputs stay refused until :meth:`release_stop`."""
        for dialog in self.prompt_dialogs:
            dialog.withdraw()
        self.prompt_dialogs.clear()
        if self.stop_control is None:
            self.replay_panel.pause()
            self.banner.setText("STOP: the replay is paused (a replay has no instruments)")
            return
        running = self.worker.busy
        reason = "STOP pressed by the operator"
        self.stop_control.press(reason)
        self.banner.commanding(reason)
        self.release_button.setEnabled(False)  # until the safe state's outcome is known
        self.release_button.show()
        self.state_label.setText("STOP latched")
        if running:
            self.log.add(f"STOP: {running} aborted, STOP latched, safe state commanded", "warning")
        else:
            self.log.add(
                "STOP: safe state commanded; no run was going. STOP latched: motion and "
                "outputs are refused until Release STOP",
                "warning",
            )

    def release_stop(self) -> bool:
        """Release STOP (the operator's explicit action): energising commands are accepted
        again. After a failed safe state the operator must first acknowledge that the rig
        was made safe by hand. Whether it was released."""
        if self.rig is None:
            return False
        if self.unsafe and self.rig.stop_latched and not self._acknowledge_unsafe():
            self.log.add("Release STOP cancelled: the rig stays latched", "warning")
            return False
        was_latched = self.rig.stop_latched
        self.rig.release_stop()  # touches no instrument: the GUI thread may call it
        self.unsafe = False
        self.banner.idle()
        self.release_button.hide()
        if self.state_label.text() == "STOP latched":
            self.state_label.setText(f"running {self.worker.busy}" if self.worker.busy else "idle")
        if was_latched:
            self.log.add(
                "STOP released by the operator: motion and output commands are accepted again",
                "warning",
            )
        return was_latched

    def _acknowledge_unsafe(self) -> bool:
        """Ask the operator to confirm the rig was made safe by hand (after NOT SAFE)."""
        answer = QtWidgets.QMessageBox.warning(
            self,
            "Release STOP",
            "The rig did NOT reach its safe state after STOP:\n\n"
            f"{self.banner.unsafe_text}\n\n"
            "Release STOP only once you have made the rig safe by hand (the emergency brake "
            "knob on the 1291BR, the amplifier and the PA5100 off). Release STOP now?",
            QtWidgets.QMessageBox.StandardButton.Yes | QtWidgets.QMessageBox.StandardButton.No,
            QtWidgets.QMessageBox.StandardButton.No,
        )
        return answer == QtWidgets.QMessageBox.StandardButton.Yes

    def open_run_file(self, path: Path) -> None:
        """Replay ``path`` and show its result (analysed in the background, from the file)."""
        path = Path(path)
        self.log.add(f"open run file {path}", "run")
        try:
            self.replay_panel.load(path)
        except Exception as error:
            self.log.add(f"cannot replay {path}: {error}", "error")
            return
        self.result_view.header.setText(f"analysing {html.escape(str(path))} ...")
        future = self._tasks.submit(load_run, path, self.protocols)
        future.add_done_callback(lambda done: self.reports.put(RunFileLoaded(path, done)))

    def _open_dialog(self) -> None:
        start = str(self.directory) if self.directory is not None else ""
        chosen, _ = QtWidgets.QFileDialog.getOpenFileName(
            self, "Open a run file", start, "labgyro run files (*.h5);;all files (*)"
        )
        if chosen:
            self.open_run_file(Path(chosen))
            self.tabs.setCurrentIndex(TABS.index("Replay"))

    def show_start_here(self) -> StartHereDialog:
        """The "start here" panel (Help > Start here)."""
        if self.start_here_dialog is None:
            self.start_here_dialog = StartHereDialog(self.protocol_panel.select, self)
        self.start_here_dialog.show()
        self.start_here_dialog.raise_()
        return self.start_here_dialog

    def _show_keys(self) -> None:
        QtWidgets.QMessageBox.information(
            self,
            "Keys",
            f"STOP: {' or '.join(STOP_KEYS)} from anywhere in the application (in an operator "
            "prompt, Esc is STOP as well). STOP latches; Release STOP (the button beside the "
            f"banner) has no key.\nPause / Resume the run: {PAUSE_KEY}.\n"
            "Open a run file: Ctrl+O.  Quit: Ctrl+Q.",
        )

    # -- reports -------------------------------------------------------------------------

    def drain(self) -> None:
        """Handle the workers' reports, then redraw the scope (the 30 Hz timer)."""
        while True:
            try:
                report = self.reports.get_nowait()
            except queue.Empty:
                break
            self._handle(report)
        self._sync_latch()
        self.prompt_dialogs = [d for d in self.prompt_dialogs if d.isVisible()]
        for dialog in list(self.prompt_dialogs):
            if dialog.request.cancelled:
                dialog.withdraw()
        if self.tabs.currentWidget() is self.scope:
            self.scope.refresh()

    def _handle(self, report: Report) -> None:
        """One report (:mod:`labgyro.gui.messages`), by its type."""
        match report:
            case ScopeBlock(block=block):
                self.scope.add_block(block)
            case LoopUpdate(record=record):
                self.loop_view.add(record)
            case RigState():
                self._on_status(report)
            case CommandDone(text=text):
                self.log.add(text)
            case CommandFailed(text=text) | WorkerError(text=text):
                self.log.add(text, "error")
            case CommandRefused(text=text):
                latched = "STOP is latched" in text  # refused by the latch: it needs the operator
                self.log.add(text, "error" if latched else "warning")
            case RunNote(text=text):
                self.log.add(text, "run")
            case RunStarted(protocol=name):
                self._on_run_started(name)
            case RunFileCreated(path=path):
                self.run_file = path
                self.run_file_label.setText(f"run file: {path}")
            case RunProgress(fraction=fraction, text=text):
                self.protocol_panel.set_progress(fraction, text)
            case RunFinished(outcome=outcome):
                self._on_run_finished(outcome)
            case RunRefused(protocol=name, text=text):
                self._on_run_refused(name, text)
            case NoteStored(text=text, utc=utc):
                self.log.add(f"note stored in the run file at {utc}: {text}", "run")
            case NoteLost(text=text):
                self.log.add(f"note NOT stored (the run had ended): {text}", "error")
            case Unsafe(text=text):
                self._on_unsafe(text)
            case SafeStateReached(error=error, seconds=seconds):
                self._on_safe_state(error, seconds)
            case PromptAsked(request=request):
                self._on_prompt(request)
            case RunFileLoaded(path=path, future=future):
                self._on_loaded(path, future)
            case WorkerEnded():
                self.log.add("the rig worker has ended: the instruments are not read", "warning")
            case _:
                self.log.add(f"not a report the window knows: {report!r}", "error")

    def _sync_latch(self) -> None:
        """Keep the banner true to the rig's latch, whoever set or released it."""
        if self.rig is None:
            return
        latched = self.rig.stop_latched
        if latched and self.release_button.isHidden():  # latched by another than STOP here
            if not self.unsafe:
                self.banner.commanding(self.rig.inhibit.reason)
            self.release_button.setEnabled(True)
            self.release_button.show()
        elif not latched and not self.release_button.isHidden():
            self.release_button.hide()
            if not self.unsafe:
                self.banner.idle()

    def _on_status(self, state: RigState) -> None:
        self.instruments.show_state(state)
        if self.rig is not None:
            self.table_panel.show_state(state)
            self.shaker_panel.show_state(state)
            self.banner.update_state(state, self.worker.generator_state)

    def _on_run_started(self, name: str) -> None:
        self.protocol_panel.set_running(name)
        for panel in self.control_panels:
            panel.setEnabled(False)
        self.state_label.setText(f"running {name}")
        self.run_file_label.setText("run file: being created ...")
        self.log.add(f"{name} started", "run")

    def _on_run_refused(self, name: str, text: str) -> None:
        self.protocol_panel.set_finished("refused", text, ())
        self._idle()
        self.log.add(f"{name}: refused before anything moved: {text}", "error")

    def _idle(self) -> None:
        for panel in self.control_panels:
            panel.setEnabled(True)
        latched = self.rig is not None and self.rig.stop_latched
        self.state_label.setText("STOP latched" if latched else "idle")

    def _on_run_finished(self, outcome: RunOutcome) -> None:
        self.last_outcome = outcome
        self._idle()
        result = outcome.result
        lines = result.lines if result is not None else ()
        self.protocol_panel.set_finished(outcome.status.value, outcome.reason, lines)
        if outcome.run_file is not None:
            self.run_file = outcome.run_file
            self.run_file_label.setText(f"run file: {outcome.run_file} ({outcome.status.value})")
        level = "run" if outcome.status is RunStatus.COMPLETE and not outcome.error else "error"
        if level == "run" and outcome.reason:
            level = "warning"
        detail = f": {outcome.reason}" if outcome.reason else ""
        self.log.add(f"{outcome.protocol} {outcome.status.value}{detail}", level)
        for line in lines:
            self.log.add(f"  {line}", "run")
        if outcome.status is RunStatus.COMPLETE and result is not None:
            protocol = self.protocols[outcome.protocol]
            self.result_view.show_result(protocol.name, protocol.title, result, outcome.run_file)
            self.tabs.setCurrentIndex(TABS.index("Results"))
            self.checklists.protocol_completed(protocol.name)
            QtCore.QTimer.singleShot(0, lambda: self._write_figures(outcome))
        elif outcome.status is RunStatus.COMPLETE:
            self.checklists.protocol_completed(outcome.protocol)

    def _write_figures(self, outcome: RunOutcome) -> None:
        """The figures as PNG next to the run file, as ``labgyro run`` writes them."""
        if outcome.result is None or outcome.run_file is None or self._closed:
            return
        for name, panels in outcome.result.figures.items():
            path = outcome.run_file.with_name(f"{outcome.run_file.stem}-{name}.png")
            try:
                save_figure(path, panels)
            except OSError as error:
                self.log.add(f"figure {path}: {error}", "error")
            else:
                self.log.add(f"figure {path}")

    def _on_unsafe(self, text: str) -> None:
        self.unsafe = True
        self.banner.unsafe(text)
        self.log.add(f"NOT SAFE: {text}", "error")
        if self.rig is not None and self.rig.stop_latched:
            self.release_button.setEnabled(True)
            self.release_button.show()

    def _on_safe_state(self, error: BaseException | None, seconds: float) -> None:
        self.last_safe_state = (error, seconds)
        self.instruments.show_instruments(self.worker.instruments)  # the generator at minimum
        if error is not None:
            self._on_unsafe(str(error))
            return
        self.unsafe = False
        self.log.add(f"safe state reached in {seconds * 1e3:.0f} ms", "warning")
        if self.rig is not None and self.rig.stop_latched:
            self.banner.safe(seconds, self.worker.safe_states, self.worker.generator_state)
            self.release_button.setEnabled(True)
            self.release_button.show()
        else:  # released meanwhile: commands may have been sent since, so no SAFE banner
            self.banner.idle()

    def _on_prompt(self, request: Any) -> None:
        if request.done or self._closed:
            return
        dialog = PromptDialog(request, self, on_stop=self.stop)
        self.prompt_dialogs.append(dialog)
        self.log.add(f"operator prompt: {request.prompt.title}", "run")
        dialog.open()

    def _on_loaded(self, path: Path, future: concurrent.futures.Future) -> None:
        try:
            stored = future.result()
        except Exception as error:
            self.result_view.header.setText(f"cannot read {html.escape(str(path))}: {error}")
            self.log.add(f"cannot read {path}: {error}", "error")
            return
        self.stored = stored
        self.result_view.show_stored(stored)
        if self.rig is None and stored.protocol is not None:  # the parameters of the run
            self.protocol_panel.select(stored.protocol_name).show_values(stored.values)
        self.log.add(f"{path}: {stored.protocol_name}, {stored.status_text}", "run")
        if stored.problem:
            self.log.add(f"{path}: {stored.problem}", "warning")

    # -- closing -------------------------------------------------------------------------

    def closeEvent(self, event: QtGui.QCloseEvent) -> None:
        """Abort any run, command the safe state, wait for the worker, close the rig."""
        if not self._closed:
            self.shutdown()
        event.accept()

    def shutdown(self) -> None:
        """What closing does (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self.timer.stop()
        for dialog in self.prompt_dialogs:
            dialog.withdraw()
        self.operator.close()
        if self.worker is not None:
            self.stop_control.press("the window was closed")
            if not self.worker.quit(timeout=60.0):
                print("labgyro gui: the rig worker did not end in 60 s", file=sys.stderr)
            self.stop_control.wait()
            try:
                self.rig.close()
            except Exception as error:
                print(f"labgyro gui: closing the rig: {error}", file=sys.stderr)
        self.replay_panel.close_player()
        self.replay_panel.timer.stop()
        self._tasks.shutdown(wait=True)

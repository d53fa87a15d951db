"""The protocol panel: choose a protocol, fill its form, dry-run it, Run, Pause, Abort, follow it.

The protocols and their forms come from :data:`protocols.registry.PROTOCOLS` alone (in
its order: an operator's day), so a protocol added there appears here. A field the
CLI's parser refuses is red with its reason, and Run stays disabled until every field
is accepted. "Dry run" lists every problem (every refused field, or else every reason
the plan is refused, :attr:`protocols.base.PlanError.problems`) in the panel and in the
log, or the plan's steps and duration; "Run" dry-runs first and refuses, with every
reason, a plan that does not pass, so nothing moves. During a run the form is
read-only and shows the values in use, and the notes line adds timestamped notes to the
run's event log. "Pause" holds the run (acquisition goes on; a step it interrupts is
done again from its start) and becomes "Resume" while the run is held
(:data:`PAUSE_KEY`). "Abort" ends the run at its next block or step; the rig is then
made safe and the data kept.

A parameter that accepts a measured value is offered the newest one of the data
directory's rig state (:meth:`labgyro.gui.forms.ParameterForm.offer_measured`), read
again when a protocol is chosen and when a run ends: a frequency sweep just finished
fills the drive frequency of the next protocol.

The buttons keep their place: the form (with the description) and the messages below
the buttons scroll within shares of the panel's height fixed by stretch, not by what
they hold.
"""

import html
from collections.abc import Callable
from pathlib import Path
from typing import Any

from PySide6 import QtCore, QtGui, QtWidgets

from labgyro.errors import InputError
from labgyro.gui.forms import ParameterForm
from labgyro.gui.style import ERROR_STYLE
from labgyro.rig_config import RigConfig
from labgyro.rig_state import RigState, state_path
from protocols.base import Plan, PlanError, Protocol, dry_run

#: The key of Pause and Resume while a run is in progress.
PAUSE_KEY = "Ctrl+P"
#: The notes line before a run (its text goes into the run file's metadata) and during one.
NOTES_BEFORE = "notes, stored with the run"
NOTES_DURING = "a note for the run's event log (Enter)"
#: The notes line's tooltip before and during a run.
NOTES_BEFORE_TIP = "operator notes: stored in the run file's metadata when Run is pressed"
NOTES_DURING_TIP = "a note added to the run's event log with the time, on Enter or Add note"

Log = Callable[[str, str], None]


def plain_text(rich: str) -> str:
    """What a rich-text label shows, as plain text."""
    document = QtGui.QTextDocument()
    document.setHtml(rich)
    return document.toPlainText()


def duration_text(seconds: float) -> str:
    """A duration for people: ``45 s``, ``12.5 min``, ``2.1 h``."""
    if seconds < 120.0:
        return f"{seconds:.0f} s"
    return f"{seconds / 60.0:.1f} min" if seconds < 7200.0 else f"{seconds / 3600.0:.1f} h"


def _scrolled(widget: QtWidgets.QWidget) -> QtWidgets.QScrollArea:
    """``widget`` in a scroll area whose height is its share of the panel, not its content's."""
    scroll = QtWidgets.QScrollArea()
    scroll.setWidget(widget)
    scroll.setWidgetResizable(True)
    scroll.setFrameShape(QtWidgets.QFrame.Shape.NoFrame)
    scroll.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
    scroll.setSizePolicy(
        QtWidgets.QSizePolicy.Policy.Preferred, QtWidgets.QSizePolicy.Policy.Ignored
    )
    return scroll


def _column(*widgets: QtWidgets.QWidget) -> QtWidgets.QWidget:
    """``widgets`` one under the other, their spare height below them."""
    column = QtWidgets.QWidget()
    layout = QtWidgets.QVBoxLayout(column)
    layout.setContentsMargins(0, 0, 4, 0)
    for widget in widgets:
        layout.addWidget(widget)
    layout.addStretch(1)
    return column


def _rich_label() -> QtWidgets.QLabel:
    label = QtWidgets.QLabel("")
    label.setWordWrap(True)
    label.setTextFormat(QtCore.Qt.TextFormat.RichText)
    label.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
    label.setAlignment(QtCore.Qt.AlignmentFlag.AlignTop | QtCore.Qt.AlignmentFlag.AlignLeft)
    return label


class ProtocolPanel(QtWidgets.QGroupBox):
    """Forms, dry run, Run, Pause/Resume, Abort, notes and progress (see module docstring).

    ``on_run(protocol, given, notes)`` starts a checked run (returns whether it was
    accepted); ``on_pause(hold)`` holds (True) or resumes (False) it and returns whether
    the run took it; ``on_abort()`` aborts it; ``on_note(text)`` adds a note to the run in
    progress (returns whether the run took it); ``on_log(text, level)`` writes to the
    window's log. ``config`` (None in a replay) is what the dry run checks against, and
    its DAQ channels fill the channel drop-downs. ``directory``: the folder of the run
    files, whose rig state the forms offer measured values from (default: the
    configuration's data directory).
    """

    def __init__(
        self,
        protocols: dict[str, Protocol],
        config: RigConfig | None,
        *,
        on_run: Callable[[Protocol, dict[str, Any], str], bool],
        on_abort: Callable[[], None],
        on_pause: Callable[[bool], bool] | None = None,
        on_note: Callable[[str], bool] | None = None,
        on_log: Log | None = None,
        directory: Path | None = None,
        parent: QtWidgets.QWidget | None = None,
    ) -> None:
        super().__init__("Protocol", parent)
        self.protocols = protocols
        self.config = config
        self._on_run, self._on_abort, self._on_pause = on_run, on_abort, on_pause
        self._on_note = on_note
        self._log = on_log or (lambda text, level: None)
        self._running = ""
        self._plan: Plan | None = None  # the plan of the last run asked for
        self.paused = False
        self.choice = QtWidgets.QComboBox()
        for name, protocol in protocols.items():
            self.choice.addItem(name, name)
            self.choice.setItemData(
                self.choice.count() - 1, protocol.title, QtCore.Qt.ItemDataRole.ToolTipRole
            )
        self.description = QtWidgets.QLabel()
        self.description.setWordWrap(True)
        self.description.setTextFormat(QtCore.Qt.TextFormat.RichText)
        channels = tuple(c.name for c in config.daq.channels) if config is not None else None
        self.forms = QtWidgets.QStackedWidget()
        self._forms: dict[str, ParameterForm] = {}
        folder = directory if directory is not None or config is None else config.data_directory
        state = RigState(state_path(folder)) if folder is not None else None
        for name, protocol in protocols.items():
            form = ParameterForm(protocol, channels, state=state)
            self._forms[name] = form
            self.forms.addWidget(form)
            for field in form.fields.values():
                field.checked.connect(self._enable_run)
        upper = _column(self.description, self.forms)
        self.notes = QtWidgets.QLineEdit()
        self.notes.setPlaceholderText(NOTES_BEFORE)
        self.notes.setToolTip(NOTES_BEFORE_TIP)
        self.note_button = QtWidgets.QPushButton("Add note")
        self.note_button.setToolTip("add the note to the run's event log, with the time")
        self.note_button.setEnabled(False)
        self.dry_run_button = QtWidgets.QPushButton("Dry run")
        self.dry_run_button.setToolTip(
            "check the form and the plan against the rig's limits and list every problem, "
            "or the plan; nothing moves"
        )
        self.run_button = QtWidgets.QPushButton("Run")
        self.run_button.setStyleSheet("QPushButton { font-weight: bold; }")
        self.abort_button = QtWidgets.QPushButton("Abort")
        self.abort_button.setToolTip("end the run at its next step; the rig is made safe")
        self.abort_button.setEnabled(False)
        self.pause_button = QtWidgets.QPushButton("Pause")
        self.pause_button.setEnabled(False)
        self.pause_shortcut = QtGui.QShortcut(QtGui.QKeySequence(PAUSE_KEY), self)
        self.pause_shortcut.setContext(QtCore.Qt.ShortcutContext.WindowShortcut)
        self.pause_shortcut.activated.connect(self.toggle_pause)
        self.progress = QtWidgets.QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setFormat("idle")
        self.progress.setValue(0)
        self.progress.setTextVisible(True)
        self.step = QtWidgets.QLabel("")  # one line: a long step is cut, whole in the tooltip
        self.step.setSizePolicy(
            QtWidgets.QSizePolicy.Policy.Ignored, QtWidgets.QSizePolicy.Policy.Fixed
        )
        self.message = _rich_label()
        self.result = _rich_label()
        self.result.setStyleSheet("QLabel { font-family: monospace; }")
        lower = _column(self.message, self.result)

        notes = QtWidgets.QHBoxLayout()
        notes.addWidget(self.notes, 1)
        notes.addWidget(self.note_button)
        buttons = QtWidgets.QHBoxLayout()
        for button in (self.dry_run_button, self.run_button, self.pause_button, self.abort_button):
            button.setMinimumWidth(64)
            buttons.addWidget(button)
        layout = QtWidgets.QVBoxLayout(self)
        layout.addWidget(self.choice)
        layout.addWidget(_scrolled(upper), 5)
        layout.addLayout(notes)
        layout.addLayout(buttons)
        layout.addWidget(self.progress)
        layout.addWidget(self.step)
        layout.addWidget(_scrolled(lower), 2)

        self.choice.currentIndexChanged.connect(self._chosen)
        self.dry_run_button.clicked.connect(self.show_dry_run)
        self.run_button.clicked.connect(self.start_run)
        self.abort_button.clicked.connect(self._on_abort)
        self.pause_button.clicked.connect(self.toggle_pause)
        self.notes.returnPressed.connect(self.add_note)
        self.note_button.clicked.connect(self.add_note)
        self._show_paused(False)
        self._chosen()
        if config is None:
            for button in (self.dry_run_button, self.run_button):
                button.setEnabled(False)
                button.setToolTip("a replayed run has no instruments")

    # -- the form ------------------------------------------------------------------------

    @property
    def protocol(self) -> Protocol:
        """The protocol chosen."""
        return self.protocols[self.choice.currentData()]

    @property
    def form(self) -> ParameterForm:
        """The chosen protocol's form."""
        return self._forms[self.protocol.name]

    def select(self, name: str) -> ParameterForm:
        """Choose protocol ``name``; its form."""
        index = self.choice.findData(name)
        if index < 0:
            raise InputError(f"no protocol {name!r}; known: {', '.join(self.protocols)}")
        self.choice.setCurrentIndex(index)
        return self.form

    def _chosen(self, *_: object) -> None:
        protocol = self.protocol
        for form in self._forms.values():  # only the shown form sets the panel's width
            ignored = QtWidgets.QSizePolicy.Policy.Ignored
            preferred = QtWidgets.QSizePolicy.Policy.Preferred
            shown = form.protocol is protocol
            form.setSizePolicy(preferred if shown else ignored, preferred if shown else ignored)
        self.forms.setCurrentWidget(self._forms[protocol.name])
        if not self._running:
            self._forms[protocol.name].offer_measured()
        self.forms.adjustSize()
        self.description.setText(
            f"<b>{html.escape(protocol.title)}</b><br>{html.escape(protocol.description)}"
        )
        self.message.clear()
        self._enable_run()

    def _enable_run(self) -> None:
        """Run is enabled when idle on a rig with every field of the form accepted."""
        problems = self.form.problems()
        self.run_button.setEnabled(self.config is not None and not self._running and not problems)
        self.run_button.setToolTip(
            "refused fields: " + "; ".join(problems)
            if problems
            else "dry-run, then run the protocol on the rig"
        )

    # -- dry run and run -----------------------------------------------------------------

    def problems(self) -> list[str]:
        """Every problem of the form's values now: each refused field, or else every reason
        the dry run refuses the plan (empty: it passes). Nothing moves."""
        return self._checked()[1]

    def _checked(self) -> tuple[Plan | None, list[str]]:
        problems = self.form.problems()
        if problems or self.config is None:
            return None, problems
        try:
            # The GUI thread checks what the steps declare; the run rehearses the plan.
            return dry_run(self.protocol, self.config, self.form.changed(), rehearse=False), []
        except PlanError as error:
            return None, list(error.problems)
        except InputError as error:
            return None, [str(error)]

    def check(self) -> Plan | None:
        """Dry-run the form's values; the plan, or None with every problem shown and logged."""
        if self.config is None:
            return None
        plan, problems = self._checked()
        if problems:
            name = self.protocol.name
            count = f"{len(problems)} problem{'s' if len(problems) > 1 else ''}"
            items = "".join(f"<li>{html.escape(problem)}</li>" for problem in problems)
            self.message.setStyleSheet(ERROR_STYLE)
            self.message.setText(
                f"<b>{html.escape(name)} refused</b>: {count}; nothing moved<ul>{items}</ul>"
            )
            self._log(f"dry run of {name} refused, {count}; nothing moved:", "error")
            for problem in problems:
                self._log(f"  - {problem}", "error")
        return plan

    def show_dry_run(self) -> Plan | None:
        """Dry-run and list the plan's steps and duration (or every problem)."""
        plan = self.check()
        if plan is None:
            return None
        steps = "".join(f"<li>{html.escape(step.description)}</li>" for step in plan.steps)
        self._show_message(
            f"<b>dry run passed</b>: {len(plan.steps)} steps, about "
            f"{duration_text(plan.duration_s)} of rig time; nothing moved<ol>{steps}</ol>"
        )
        self._log(
            f"dry run of {plan.protocol.name} passed: {len(plan.steps)} steps, about "
            f"{duration_text(plan.duration_s)}",
            "info",
        )
        return plan

    def start_run(self) -> bool:
        """Dry-run, then ask for the run; whether it was started."""
        if self._running:
            return False
        plan = self.check()
        if plan is None:
            return False
        self._plan = plan
        self._show_message(
            f"running {html.escape(plan.protocol.name)}: about {duration_text(plan.duration_s)}"
            " of rig time"
        )
        return self._on_run(plan.protocol, self.form.changed(), self.notes.text())

    def message_text(self) -> str:
        """The message shown, as plain text."""
        return plain_text(self.message.text())

    def result_text(self) -> str:
        """The result lines shown, as plain text."""
        return plain_text(self.result.text())

    def show_error(self, text: str) -> None:
        """Show ``text`` (plain) as an error under the buttons (a refused run)."""
        self.message.setStyleSheet(ERROR_STYLE)
        self.message.setText(html.escape(text))

    def _show_message(self, text: str) -> None:
        self.message.setStyleSheet("")
        self.message.setText(text)

    # -- notes ---------------------------------------------------------------------------

    def add_note(self) -> bool:
        """During a run: add the notes line to the run's event log (it is then cleared);
        whether the run took it. Before a run the line is the run's metadata notes."""
        text = self.notes.text().strip()
        if not self._running or not text or self._on_note is None:
            return False
        if not self._on_note(text):
            return False
        self.notes.clear()
        return True

    # -- following a run -----------------------------------------------------------------

    def set_running(self, name: str) -> None:
        """A run of ``name`` started: the form shows the values in use, read-only."""
        self._running = name
        form = self._forms[name]
        if self._plan is not None and self._plan.protocol.name == name:
            form.show_values(self._plan.values)
        form.set_read_only(True)
        self.run_button.setEnabled(False)
        self.dry_run_button.setEnabled(False)
        self.choice.setEnabled(False)
        self.abort_button.setEnabled(True)
        self.pause_button.setEnabled(self._on_pause is not None)
        self.note_button.setEnabled(self._on_note is not None)
        self.notes.clear()  # its text went into the run file's metadata
        self.notes.setPlaceholderText(NOTES_DURING)
        self.notes.setToolTip(NOTES_DURING_TIP)
        self._show_paused(False)
        self.progress.setValue(0)
        self.step.clear()
        self.step.setToolTip("")
        self.result.clear()

    def toggle_pause(self) -> bool:
        """Pause the run, or resume it if paused (the button, :data:`PAUSE_KEY`); whether
        the run took it."""
        if not self._running or self._on_pause is None or not self.pause_button.isEnabled():
            return False
        hold = not self.paused
        if not self._on_pause(hold):
            return False
        self._show_paused(hold)
        return True

    def _show_paused(self, paused: bool) -> None:
        self.paused = paused
        self.pause_button.setText("Resume" if paused else "Pause")
        self.pause_button.setStyleSheet("QPushButton { font-weight: bold; }" if paused else "")
        self.pause_button.setToolTip(
            f"go on with the run ({PAUSE_KEY}): the interrupted step runs again from its start"
            if paused
            else f"hold the run ({PAUSE_KEY}); acquisition goes on, the step it interrupts is "
            "done again from its start on Resume"
        )
        if self._running:
            self.progress.setFormat(
                f"{self._running}: paused at %p%" if paused else f"{self._running}: %p%"
            )

    def set_progress(self, fraction: float, text: str) -> None:
        """How far the run is."""
        self.progress.setValue(round(1000 * max(0.0, min(1.0, fraction))))
        if text:
            self.step.setText(text)
            self.step.setToolTip(text)

    def set_finished(self, status: str, reason: str, lines: tuple[str, ...]) -> None:
        """The run ended (or was refused before it began): the form is editable again."""
        name = self._running
        self._running = ""
        if name:
            self._forms[name].set_read_only(False)
        self.form.offer_measured()
        self.dry_run_button.setEnabled(self.config is not None)
        self._enable_run()
        self.choice.setEnabled(True)
        self.abort_button.setEnabled(False)
        self._show_paused(False)
        self.pause_button.setEnabled(False)
        self.note_button.setEnabled(False)
        self.notes.setPlaceholderText(NOTES_BEFORE)
        self.notes.setToolTip(NOTES_BEFORE_TIP)
        self.progress.setFormat(status)
        if status == "complete":
            self.progress.setValue(1000)
            if reason:
                self.show_error(f"complete, but {reason}")
            else:
                self._show_message("<b>complete</b>")
        else:
            self.show_error(f"{status}: {reason}")
        self.result.setText(html.escape("\n".join(lines)).replace("\n", "<br>"))

"""Task panel: parameters of a FlatBlank with a metrics preview, inside one transaction.

OK commits the transaction (one Undo step); Cancel aborts it, which removes a new blank
or restores an edited one.  Errors go to the report view and a message box.
"""

from __future__ import annotations

import FreeCAD as App
import FreeCADGui as Gui
from PySide2 import QtWidgets

from .common import recompute_blank, report_error
from .parameters import PARAMETERS

#: The panel on screen, if any (macros and the GUI test accept it through this).
ACTIVE = None

#: Widget kind of each property type (the rest are number fields).
WIDGETS = {"App::PropertyEnumeration": "enum", "App::PropertyBool": "bool", "App::PropertyInteger": "int"}
# (property, widget kind, minimum, maximum, decimals or None), from the FlatBlank's parameters
FIELDS = [(p.name, WIDGETS.get(p.type, "float"), p.low, p.high, p.decimals) for p in PARAMETERS]


def _value(obj, name):
    v = getattr(obj, name)
    return v.Value if hasattr(v, "Value") else v


class FlattenTaskPanel:
    """Edit a FlatBlank's parameters; ``Preview`` recomputes and shows the metrics."""

    def __init__(self, obj, new):
        self.obj = obj
        self.new = new
        self.form = QtWidgets.QWidget()
        self.form.setWindowTitle("Flatten faces" if new else "Edit blank")
        lay = QtWidgets.QFormLayout(self.form)
        self.widgets = {}
        for name, kind, lo, hi, dec in FIELDS:  # one iteration per parameter
            if kind == "enum":
                w = QtWidgets.QComboBox()
                w.addItems(obj.getEnumerationsOfProperty(name))
                w.setCurrentText(str(getattr(obj, name)))
            elif kind == "bool":
                w = QtWidgets.QCheckBox()
                w.setChecked(bool(getattr(obj, name)))
            elif kind == "int":
                w = QtWidgets.QSpinBox()
                w.setRange(int(lo), int(hi))
                w.setValue(int(getattr(obj, name)))
            else:
                w = QtWidgets.QDoubleSpinBox()
                w.setRange(lo, hi)
                w.setDecimals(dec)
                w.setValue(float(_value(obj, name)))
            w.setToolTip(obj.getDocumentationOfProperty(name))
            lay.addRow(name, w)
            self.widgets[name] = w
        self.preview_button = QtWidgets.QPushButton("Preview")
        self.preview_button.clicked.connect(self.preview)
        lay.addRow(self.preview_button)
        self.metrics = QtWidgets.QLabel()
        self.metrics.setWordWrap(True)
        lay.addRow(self.metrics)
        self.warnings = QtWidgets.QLabel()  # first row: seen without scrolling
        self.warnings.setWordWrap(True)
        self.warnings.setStyleSheet("color: #a04000")
        lay.insertRow(0, self.warnings)
        self.show_metrics()

    # ------------------------------------------------------------------ entry points
    @classmethod
    def start_new(cls, source, create):
        """Create a blank with ``create(source, doc=doc)`` (``feature.create``) and edit it.

        The creator comes as an argument so that this panel, which the blank's view provider
        opens, does not import the feature module back.
        """
        doc = source[0][0].Document
        doc.openTransaction("Flatten faces")
        try:
            obj = create(source, doc=doc)
        except Exception:
            doc.abortTransaction()
            raise
        return cls._show(obj, True)

    @classmethod
    def start_edit(cls, obj):
        obj.Document.openTransaction("Edit blank")
        return cls._show(obj, False)

    @classmethod
    def _show(cls, obj, new):
        global ACTIVE
        panel = cls(obj, new)
        ACTIVE = panel
        Gui.Control.showDialog(panel)
        panel.preview()
        return panel

    # ------------------------------------------------------------------ work
    def apply(self):
        for name, kind, *_ in FIELDS:  # one iteration per parameter
            w = self.widgets[name]
            if kind == "enum":
                setattr(self.obj, name, w.currentText())
            elif kind == "bool":
                setattr(self.obj, name, w.isChecked())
            else:
                setattr(self.obj, name, w.value())

    def preview(self):
        """Apply the values and recompute; True on success."""
        try:
            self.apply()
            recompute_blank(self.obj)
        except Exception as exc:  # the blank reported it in the report view already
            self.metrics.setText(f"<b>Error:</b> {exc}")
            self.warnings.setText(f"<b>Error:</b> {exc}")
            return False
        self.show_metrics()
        return True

    def show_metrics(self):
        o = self.obj
        if o.Shape.isNull():
            self.metrics.setText("Press Preview to compute the blank.")
            return
        bb = o.Shape.BoundBox
        self.warnings.setText("<br>".join(o.Warnings))
        self.metrics.setText(
            f"{o.Elements} elements, {o.Iterations} iterations ({o.StopReason})<br>"
            f"blank {bb.XLength:.2f} x {bb.YLength:.2f} mm, area {o.Shape.Area:.2f} mm^2 "
            f"(surface {o.Area3D.Value:.2f})<br>"
            f"area distortion {o.AreaDistortion}, angle distortion {o.AngleDistortion}, "
            f"max area strain {o.MaxAreaStrain}, flipped {o.FlippedElements}"
        )

    # ------------------------------------------------------------------ dialog buttons
    def accept(self):
        global ACTIVE
        if not self.preview():
            report_error("Flatten faces", self.metrics.text().replace("<b>Error:</b> ", ""))
            return False
        self.obj.Document.commitTransaction()
        self._close()
        return True

    def _close(self):
        global ACTIVE
        Gui.Control.closeDialog()
        if not self.new and Gui.ActiveDocument is not None:
            Gui.ActiveDocument.resetEdit()
        ACTIVE = None

    def reject(self):
        global ACTIVE
        doc = self.obj.Document
        doc.abortTransaction()
        self._close()
        doc.recompute()
        return True

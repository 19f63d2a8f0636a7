"""Task panel: parameters of a FlatBlank with a metrics preview, inside one transaction.

OK commits the transaction (one Undo step); Cancel aborts it, which removes a new blank
or restores an edited one.  Errors go to the report view and a message box.
"""

from __future__ import annotations

import re

import FreeCAD as App
import FreeCADGui as Gui
from PySide import QtGui  # FreeCAD's shim: PySide2 or PySide6, widgets inside QtGui

from rreo_core.errors import RreoError
from rreo_core.options import freecad_fields

from .common import QT_TRANSLATE_NOOP, icon, recompute_blank, report_error, translate
from .parameters import PARAMETERS, not_offered, zero_means

#: The panel on screen, if any (macros and the GUI test accept it through this).
ACTIVE = None

#: Widget kind of each property type (the rest are plain number fields).
WIDGETS = {
    "App::PropertyEnumeration": "enum",
    "App::PropertyBool": "bool",
    "App::PropertyInteger": "int",
    "App::PropertyLength": "length",
}
#: Unit of the quantity fields (FreeCAD shows it in the user's unit schema).
UNITS = {"length": "mm"}
#: A number field with more decimals than this shows its value in scientific notation (1e-09).
SCIENTIFIC_DECIMALS = 6
#: Properties whose value 0 stands for the contract's None, and what it means (their row label says it).
ZERO = {prop.name: zero_means(f.name) for f, prop in freecad_fields() if prop.none_as == 0}
#: Row label of each property, written out so that ``lupdate`` collects them for translation
#: (tests/test_addon_package.py checks that every property has one).
LABELS = {
    "Theta": QT_TRANSLATE_NOOP("RREO", "Theta"),
    "PoissonRatio": QT_TRANSLATE_NOOP("RREO", "Poisson ratio"),
    "Tolerance": QT_TRANSLATE_NOOP("RREO", "Tolerance"),
    "MaxIterations": QT_TRANSLATE_NOOP("RREO", "Max iterations"),
    "InitialMap": QT_TRANSLATE_NOOP("RREO", "Initial map"),
    "SolverMode": QT_TRANSLATE_NOOP("RREO", "Solver mode"),
    "AreaStrain": QT_TRANSLATE_NOOP("RREO", "Area strain"),
    "ElementStiffness": QT_TRANSLATE_NOOP("RREO", "Element stiffness"),
    "ElementType": QT_TRANSLATE_NOOP("RREO", "Element type"),
    "ElementSize": QT_TRANSLATE_NOOP("RREO", "Element size"),
    "Deflection": QT_TRANSLATE_NOOP("RREO", "Deflection"),
    "Seams": QT_TRANSLATE_NOOP("RREO", "Seams"),
    "MaxElements": QT_TRANSLATE_NOOP("RREO", "Max elements"),
    "MaxStrain": QT_TRANSLATE_NOOP("RREO", "Max strain"),
    "MaxCuts": QT_TRANSLATE_NOOP("RREO", "Max cuts"),
    "MaxCutSeconds": QT_TRANSLATE_NOOP("RREO", "Cut time limit"),
    "StrainRadius": QT_TRANSLATE_NOOP("RREO", "Strain radius"),
    "Kerf": QT_TRANSLATE_NOOP("RREO", "Kerf"),
    "Force": QT_TRANSLATE_NOOP("RREO", "Force"),
    "Thickness": QT_TRANSLATE_NOOP("RREO", "Thickness"),
    "KFactor": QT_TRANSLATE_NOOP("RREO", "K factor"),
    "Side": QT_TRANSLATE_NOOP("RREO", "Side"),
    "OutlineMode": QT_TRANSLATE_NOOP("RREO", "Outline mode"),
    "OutlineTolerance": QT_TRANSLATE_NOOP("RREO", "Outline tolerance"),
    "SeamEdges": QT_TRANSLATE_NOOP("RREO", "Seam edges"),
}


def _kind(p):
    kind = WIDGETS.get(p.type, "float")
    return "scientific" if kind == "float" and (p.decimals or 0) > SCIENTIFIC_DECIMALS else kind


# (property, widget kind, minimum, maximum, decimals or None), from the FlatBlank's parameters
FIELDS = [(p.name, _kind(p), p.low, p.high, p.decimals) for p in PARAMETERS]


def _value(obj, name):
    v = getattr(obj, name)
    return v.Value if hasattr(v, "Value") else v


def field_label(name):
    """The row label of a property: "ElementSize" -> "Element size" (translated).

    A property without an entry in :data:`LABELS` gets its name in words, untranslated.
    """
    words = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", " ", name).split()
    label = translate("RREO", LABELS[name]) if name in LABELS else " ".join(words[:1] + [w.lower() for w in words[1:]])
    if name not in ZERO:
        return label
    return label + " " + (translate("RREO", "(0 = off)") if ZERO[name] == "off" else translate("RREO", "(0 = auto)"))


def offered_choices(obj, name):
    """``(labels, why_not)``: the enumeration labels the panel offers, and why some are left out.

    The property's own enumeration, which the blank sets from :func:`parameters.offered_choices`
    (quads only where they can be made), so the panel and the property editor offer the same.
    """
    return list(obj.getEnumerationsOfProperty(name)), not_offered(name)


def make_field(obj, name, kind, lo, hi, dec):
    """The editor widget of one property, filled with its value, tooltip from its documentation."""
    tip = obj.getDocumentationOfProperty(name)
    if kind == "enum":
        w = QtGui.QComboBox()
        labels, why = offered_choices(obj, name)
        w.addItems(labels)
        current = str(getattr(obj, name))
        w.setCurrentIndex(labels.index(current) if current in labels else 0)
        tip = f"{tip}\n{why}" if why else tip
    elif kind == "bool":
        w = QtGui.QCheckBox()
        w.setChecked(bool(getattr(obj, name)))
    elif kind == "int":
        w = QtGui.QSpinBox()
        w.setRange(int(lo), int(hi))
        w.setValue(int(getattr(obj, name)))
    elif kind in UNITS:
        # a quantity field: the value with its unit, expressions (f(x)) bound to the property
        w = Gui.UiLoader().createWidget("Gui::QuantitySpinBox")
        w.setProperty("unit", UNITS[kind])
        w.setProperty("minimum", float(lo))
        w.setProperty("maximum", float(hi))
        w.setProperty("rawValue", float(_value(obj, name)))
        Gui.ExpressionBinding(w).bind(obj, name)
    elif kind == "scientific":
        # a spin box would show 1e-9 as 0.000000001000: a validated text field instead
        w = QtGui.QLineEdit(f"{float(_value(obj, name)):g}")
        validator = QtGui.QDoubleValidator(float(lo), float(hi), int(dec), w)
        validator.setNotation(QtGui.QDoubleValidator.ScientificNotation)
        w.setValidator(validator)
    else:
        w = QtGui.QDoubleSpinBox()
        w.setRange(lo, hi)
        w.setDecimals(dec)
        w.setValue(float(_value(obj, name)))
    w.setToolTip(tip)
    return w


def field_value(kind, w):
    """The property value a field holds (a quantity field's value in its unit, mm)."""
    if kind == "enum":
        return w.currentText()
    if kind == "bool":
        return w.isChecked()
    if kind in UNITS:
        return float(w.property("rawValue"))
    if kind == "scientific":
        return float(w.text())
    return w.value()


def set_field(kind, w, value):
    """Put ``value`` (a property value) into a field, as a user typing it would."""
    if kind == "enum":
        w.setCurrentIndex(w.findText(str(value)))
    elif kind == "bool":
        w.setChecked(bool(value))
    elif kind in UNITS:
        w.setProperty("rawValue", float(value))
    elif kind == "scientific":
        w.setText(f"{float(value):g}")
    else:
        w.setValue(value)


class FlattenTaskPanel:
    """Edit a FlatBlank's parameters; ``Preview`` recomputes and shows the metrics."""

    def __init__(self, obj, new):
        self.obj = obj
        self.new = new
        #: The message of the last failed preview, and whether the blank put it in the report view.
        self.last_error = ""
        self.error_reported = False
        self.form = QtGui.QWidget()
        self.form.setWindowTitle(translate("RREO", "Flatten faces") if new else translate("RREO", "Edit blank"))
        self.form.setWindowIcon(QtGui.QIcon(icon("RREO_Flatten")))
        lay = QtGui.QFormLayout(self.form)
        # the combo view is narrow: a label that leaves no room for its field puts it below
        lay.setRowWrapPolicy(QtGui.QFormLayout.WrapLongRows)
        # the result first: warnings, metrics and Preview are seen without scrolling past the
        # parameters (the combo view shows about a dozen rows)
        self.warnings = QtGui.QLabel()
        self.warnings.setWordWrap(True)
        self.warnings.setStyleSheet("color: #a04000")
        self.warnings.hide()  # shown when there is a warning or an error
        lay.addRow(self.warnings)
        self.metrics = QtGui.QLabel()
        self.metrics.setWordWrap(True)
        lay.addRow(self.metrics)
        self.preview_button = QtGui.QPushButton(translate("RREO", "Preview"))
        self.preview_button.clicked.connect(self.preview)
        lay.addRow(self.preview_button)
        self.widgets = {}
        self.kinds = {}
        for name, kind, lo, hi, dec in FIELDS:  # one iteration per parameter
            w = make_field(obj, name, kind, lo, hi, dec)
            lay.addRow(field_label(name), w)
            self.widgets[name] = w
            self.kinds[name] = kind
        lay.addRow(field_label("SeamEdges"), self._seam_row())
        self.show_metrics()

    def _seam_row(self):
        """The picked seam edges, a button that takes the edges selected in the 3D view and one that
        clears them (the ``SeamEdges`` links)."""
        row = QtGui.QWidget()
        box = QtGui.QHBoxLayout(row)
        box.setContentsMargins(0, 0, 0, 0)
        self.seam_label = QtGui.QLabel()
        self.seam_label.setWordWrap(True)
        self.seam_label.setToolTip(self.obj.getDocumentationOfProperty("SeamEdges"))
        self.seam_pick = QtGui.QPushButton(translate("RREO", "Use selected edges"))
        self.seam_pick.setToolTip(translate("RREO", "Select edges of the part in the 3D view (Ctrl+click for "
                                                    "several), then press this: the blank is cut open along them"))
        self.seam_pick.clicked.connect(self.pick_seam_edges)
        self.seam_clear = QtGui.QPushButton(translate("RREO", "Clear"))
        self.seam_clear.clicked.connect(self.clear_seam_edges)
        box.addWidget(self.seam_label, 1)
        box.addWidget(self.seam_pick)
        box.addWidget(self.seam_clear)
        self._show_seam_edges()
        return row

    def _show_seam_edges(self):
        links = list(self.obj.SeamEdges)
        text = "; ".join(f"{o.Label}: {', '.join([s] if isinstance(s, str) else s)}" for o, s in links if o is not None)
        self.seam_label.setText(text or translate("RREO", "none (the Seams rule)"))
        self.seam_clear.setEnabled(bool(links))

    def pick_seam_edges(self):
        """Set ``SeamEdges`` to the edges selected in the 3D view; True when there were any."""
        picked = []
        for sel in Gui.Selection.getSelectionEx():  # one per selected object, as the faces are picked
            names = tuple(n for n in sel.SubElementNames if n.startswith("Edge"))
            if names:
                picked.append((sel.Object, names))
        if not picked:
            self.warnings.setText(translate("RREO", "Select one or more edges of the part in the 3D view first."))
            self.warnings.setVisible(True)
            return False
        self.obj.SeamEdges = picked
        self._show_seam_edges()
        return True

    def clear_seam_edges(self):
        self.obj.SeamEdges = []
        self._show_seam_edges()

    def field(self, name):
        """The value of the field of property ``name``."""
        return field_value(self.kinds[name], self.widgets[name])

    def set(self, name, value):
        """Set the field of property ``name`` (macros, tests)."""
        set_field(self.kinds[name], self.widgets[name], value)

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
        for name, *_ in FIELDS:  # one iteration per parameter
            setattr(self.obj, name, self.field(name))

    def preview(self):
        """Apply the values and recompute; True on success."""
        try:
            self.apply()
            recompute_blank(self.obj)
        except Exception as exc:  # an engine error is in the report view already (the blank's own)
            self.last_error = str(exc)
            self.error_reported = isinstance(exc, RreoError)
            error = translate("RREO", "Error")
            self.warnings.setText(f"<b>{error}:</b> {exc}")  # the first row: seen without scrolling
            self.warnings.setVisible(True)
            self.metrics.setText(translate("RREO", "No blank: the error is shown at the top."))
            return False
        self.show_metrics()
        return True

    def show_metrics(self):
        o = self.obj
        if o.Shape.isNull():
            self.metrics.setText(translate("RREO", "Press Preview to compute the blank."))
            return
        bb = o.Shape.BoundBox
        self.warnings.setText("<br>".join(o.Warnings))
        self.warnings.setVisible(bool(o.Warnings))  # no empty row above the metrics
        self.metrics.setText("<br>".join([
            translate("RREO", "{elements} elements, {iterations} iterations ({reason})").format(
                elements=o.Elements, iterations=o.Iterations, reason=o.StopReason),
            translate("RREO", "blank {width:.2f} x {height:.2f} mm, area {area:.2f} mm^2 (surface {surface:.2f})").format(
                width=bb.XLength, height=bb.YLength, area=o.Shape.Area, surface=o.Area3D.Value),
            translate("RREO", "area distortion {area}, angle distortion {angle}, max area strain {strain}, "
                              "flipped {flipped}").format(
                area=o.AreaDistortion, angle=o.AngleDistortion, strain=o.MaxAreaStrain, flipped=o.FlippedElements),
        ]))

    # ------------------------------------------------------------------ dialog buttons
    def accept(self):
        global ACTIVE
        if not self.preview():
            report_error(translate("RREO", "Flatten faces"), self.last_error, console=not self.error_reported)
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

"""The FlatBlank's editable properties: the flatten options of the contract, then FreeCAD's own.

Its own module (no FreeCAD import) so that the feature and the task panel both read it without
importing each other; it also holds the one rule of which enumeration labels this FreeCAD offers
(:func:`offered_choices`), for the property editor and the task panel alike.
"""

from __future__ import annotations

from typing import NamedTuple

from rreo_core.cad.defaults import PREVIEW_ELEMENTS
from rreo_core.options import freecad_fields, spec_of
from rreo_core.outline import DEFAULT_TOLERANCE_MM

from .common import quads_unavailable

#: Geometry of Shape and Sketch: lines and arcs fitted within the tolerance, or chords only.
OUTLINE_MODES = ["arcs", "lines"]
#: Default chord deviation when simplifying the outline for Shape, Sketch and DXF (mm).
DEFAULT_OUTLINE_TOLERANCE_MM = DEFAULT_TOLERANCE_MM
#: Upper end of an editor field whose option has no upper bound.
FIELD_MAX = 1e6
#: Contract fields whose FlatBlank default differs from the command line's, and why: a new blank
#: is a preview that must come in seconds, refined by raising MaxElements or setting Deflection
#: (README, "Responsive by default"); files keep the value they were saved with.
INTERACTIVE_DEFAULTS = {"max_elements": PREVIEW_ELEMENTS}
#: Contract fields whose None (the property's 0) switches something off rather than choosing a
#: value automatically: no relief cuts, no kerf condition, no thickness (the face itself), no time
#: budget for the cuts.
#: tests/test_addon_package.py keeps it equal to the fields whose doc says "default: no...".
ZERO_IS_OFF = frozenset({"max_strain", "kerf", "thickness", "max_cut_seconds"})
#: What a property's 0 stands for, in the words of its tooltip.
ZERO_MEANS = {"auto": "automatic", "off": "none"}


def zero_means(field_name):
    """``"off"`` or ``"auto"``: what 0 means for the property of contract field ``field_name``."""
    return "off" if field_name in ZERO_IS_OFF else "auto"


class Parameter(NamedTuple):
    """An editable FlatBlank property: how it is stored and the range its editor offers.

    ``field`` is the :class:`rreo_core.FlattenOptions` field it holds (None for FreeCAD-only
    parameters such as the Sketch's geometry); ``choices`` are an enumeration's labels.
    """

    type: str
    name: str
    group: str
    tooltip: str
    default: object
    choices: tuple = ()
    low: float | None = None
    high: float | None = None
    decimals: int | None = None
    field: str | None = None


def _contract_parameter(field, prop):
    """The Parameter of a contract field, its editor range from the field's bounds."""
    spec = spec_of(field)
    step = 10.0 ** -(prop.decimals or 0)
    low = prop.none_as if prop.none_as is not None else spec.low
    if low is not None and spec.low_open and prop.none_as is None:
        low += step
    high = spec.high if spec.high is not None else (FIELD_MAX if spec.kind in ("real", "count") else None)
    if high is not None and spec.high_open:
        high -= step
    choices = tuple(prop.to_property(c) for c in spec.choices)
    zero = f", 0 = {ZERO_MEANS[zero_means(field.name)]}" if prop.none_as is not None else ""
    unit = f" ({spec.unit}{zero})" if spec.unit else ""
    default = INTERACTIVE_DEFAULTS.get(field.name, field.default)
    if default != field.default:
        unit += f"; {default} here, a preview in seconds ({field.default} on the command line)"
    return Parameter(prop.type, prop.name, prop.group, spec.doc + unit, prop.to_property(default), choices,
                     low, high, prop.decimals, field.name)


#: Every editable property: the flatten options from the contract, then FreeCAD's own.
PARAMETERS = [_contract_parameter(f, prop) for f, prop in freecad_fields()] + [
    Parameter("App::PropertyEnumeration", "OutlineMode", "Outline",
              "Geometry of Shape, Sketch and DXF: lines and arcs within OutlineTolerance, or chords only",
              OUTLINE_MODES[0], tuple(OUTLINE_MODES)),
    Parameter("App::PropertyLength", "OutlineTolerance", "Outline", "Largest deviation of Shape, Sketch and DXF from the developed outline (mm)",
              DEFAULT_OUTLINE_TOLERANCE_MM, low=0.0, high=10.0, decimals=4),
]
ENUMS = {p.name: list(p.choices) for p in PARAMETERS if p.choices}



#: Enumeration labels that only some FreeCADs can use: ``{property: {label: why_not()}}``,
#: ``why_not`` returning "" where the label can be used.
CONDITIONAL_CHOICES = {"ElementType": {"Quads": quads_unavailable}}


def not_offered(name):
    """Why some labels of enumeration property ``name`` are not offered in this FreeCAD, or ""."""
    return "\n".join(why for why in (f() for f in CONDITIONAL_CHOICES.get(name, {}).values()) if why)


def offered_choices(name, choices, current=None):
    """The labels enumeration property ``name`` offers in this FreeCAD, in the order of ``choices``.

    A label of :data:`CONDITIONAL_CHOICES` is left out where it cannot be used (Quads without
    OCP and gmsh in FreeCAD's Python), except the ``current`` value: a file saved where it could
    be used keeps its setting, and its recompute says why it fails here.

    Examples
    --------
    >>> offered_choices("SolverMode", ("fast", "paper"))
    ['fast', 'paper']
    """
    cond = CONDITIONAL_CHOICES.get(name, {})
    return [c for c in choices if c == current or c not in cond or not cond[c]()]

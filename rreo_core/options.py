"""The option contract of a flatten: one frozen dataclass, every front end generated from it.

:class:`FlattenOptions` holds every option of a flatten (solver, meshing of CAD faces,
input units, outline output, force) with its default, its one-line doc, its unit, its
choices and its validation.  The command line's flags (``rreo_core.cli.add_flatten_arguments``),
the FreeCAD ``FlatBlank`` properties and task-panel fields (``freecad_workbench.feature``)
and the CadQuery keywords (``rreo_core.cad.cadquery.flatten_faces``) are generated from the
fields, and all of them validate through :meth:`FlattenOptions.__post_init__`.

Adding an option is one line here (a field made by :func:`option`), plus its use::

    thickness: Optional[float] = option(None, "sheet thickness", group="output", kind="real",
                                        low=0.0, low_open=True, optional=True, unit="mm")

>>> o = FlattenOptions(nu=0.45, init="projection")
>>> o.solver_kwargs()["nu"], o.max_iter
(0.45, 300)
>>> FlattenOptions(max_iter=2.5)
Traceback (most recent call last):
...
rreo_core.errors.InputError: max_iter must be a whole number >= 0, got 2.5 (max_iter: iteration cap)
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
from typing import Optional

import numpy as np

from .errors import InputError

#: The seams option's form of a list of mesh edges: vertex-id pairs ``a-b`` separated by commas or blanks.
SEAM_EDGES_PATTERN = r"\s*\d+\s*-\s*\d+(\s*[,; ]\s*\d+\s*-\s*\d+)*\s*"
#: The seams option's form of a list of B-rep edges (CAD input): FreeCAD's names ``EdgeN`` (1-based).
SEAM_BREP_PATTERN = r"\s*Edge\d+(\s*[,; ]\s*Edge\d+)*\s*"
#: The seams choices the CAD mesher knows (:data:`rreo_core.cad.seams.SEAM_MODES`).
SEAM_CHOICES_CAD = ("auto", "cut", "weld")

#: Input length units and their factor to millimetres.
UNITS = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "ft": 304.8, "um": 1e-3}

#: The groups of options, in the order front ends show them.
GROUPS = ("solver", "mesh", "input", "output", "sheet")

#: Metadata key of a field's :class:`OptionSpec`.
SPEC_KEY = "rreo"


@dataclasses.dataclass(frozen=True)
class FreeCADProperty:
    """How a field appears on FreeCAD's ``FlatBlank``.

    ``labels`` maps contract values to the enumeration labels stored in documents (kept
    for files saved before the contract); ``none_as`` is the property value that stands for
    the field's ``None`` (automatic), since FreeCAD properties cannot hold None.
    """

    name: str
    type: str
    group: str
    decimals: Optional[int] = None
    labels: Optional[dict] = None
    none_as: Optional[float] = None

    def to_property(self, value):
        """The property value of a contract value."""
        if value is None:
            return self.none_as
        return self.labels.get(value, value) if self.labels else value

    def from_property(self, value):
        """The contract value of a property value (Quantity, label, ``none_as``)."""
        value = getattr(value, "Value", value)  # App::PropertyLength gives a Quantity
        if self.labels:
            back = {v: k for k, v in self.labels.items()}
            return back.get(str(value), str(value))
        if self.none_as is not None and value == self.none_as:
            return None
        return value


@dataclasses.dataclass(frozen=True)
class OptionSpec:
    """What a field accepts and where it appears.

    Attributes
    ----------
    doc : str
        One line: what the option does (help text, tooltip, docstring).
    group : str
        One of :data:`GROUPS`.
    kind : {"real", "count", "choice", "flag"}
        A finite real number, a whole number, one of ``choices``, or a bool.
    choices : tuple of str
    low, high : float, optional
        Bounds of a number; ``low_open`` / ``high_open`` exclude them.
    optional : bool
        None is accepted and means "automatic" (say what it does in ``doc``).
    unit : str, optional
        Unit of a number ("mm", "rad").
    words : tuple of str
        Words a number option also accepts (``"auto"`` for the thickness).
    pattern : (str, str), optional
        A regular expression a choice may match instead of being one of ``choices``, and its
        form in words.
    cadquery : bool
        Accepted as a keyword by ``flatten_faces`` (CAD shapes carry their own units).
    freecad : FreeCADProperty, optional
        The FlatBlank property holding it, if FreeCAD offers it.
    """

    doc: str
    group: str
    kind: str
    choices: tuple = ()
    low: Optional[float] = None
    high: Optional[float] = None
    low_open: bool = False
    high_open: bool = False
    optional: bool = False
    unit: Optional[str] = None
    words: tuple = ()
    pattern: Optional[tuple] = None
    cadquery: bool = True
    freecad: Optional[FreeCADProperty] = None

    @property
    def title(self) -> str:
        """The doc's first clause ("Poisson's ratio (plane stress)"), for error messages."""
        return re.split(r"[:;]| \(default", self.doc)[0].strip()

    def need(self) -> str:
        """In words, what a value must be ("a number in (0, 1]", "positive")."""
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices) + (" or " + self.pattern[1] if self.pattern else "")
        if self.kind == "flag":
            return "True or False"
        what = "a whole number" if self.kind == "count" else "a finite number"
        lo, hi = self.low, self.high
        if lo is not None and hi is not None:
            rng = f"{'(' if self.low_open else '['}{lo:g}, {hi:g}{')' if self.high_open else ']'}"
            what = f"{what} in {rng}"
        elif lo is not None and lo == 0 and self.low_open:
            what = f"a positive {'whole number' if self.kind == 'count' else 'number'}"
        elif lo is not None:
            what = f"{what} {'>' if self.low_open else '>='} {lo:g}"
        return what + "".join(f" or {w!r}" for w in self.words)

    def parse(self, value):
        """``(normalised value, None)``, or ``(None, why)`` when ``value`` is refused."""
        need = self.need() + (f" ({self.unit})" if self.unit else "")
        refused = (None, f"must be {need}, got {value!r}")
        if value is None:
            return (None, None) if self.optional else refused
        if isinstance(value, str) and value in self.words:
            return value, None
        if self.kind == "flag":
            return (bool(value), None) if isinstance(value, (bool, np.bool_)) else refused
        if self.kind == "choice":
            ok = isinstance(value, str) and (value in self.choices or bool(self.pattern and re.fullmatch(self.pattern[0], value)))
            return (str(value), None) if ok else refused
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            return None, f"must be {need}, got {type(value).__name__} {value!r}"
        if self.kind == "count":
            if not isinstance(value, numbers.Integral) and not float(value).is_integer():
                return refused
            v = int(value)
        else:
            v = float(value)
            if not math.isfinite(v):
                return None, f"must be {need} (finite), got {value!r}"
        lo_bad = self.low is not None and (v <= self.low if self.low_open else v < self.low)
        hi_bad = self.high is not None and (v >= self.high if self.high_open else v > self.high)
        return refused if lo_bad or hi_bad else (v, None)


def option(default, doc, *, group, kind, **spec):
    """A field of :class:`FlattenOptions`: its default and its :class:`OptionSpec`."""
    return dataclasses.field(default=default, metadata={SPEC_KEY: OptionSpec(doc, group, kind, **spec)})


def spec_of(field: dataclasses.Field) -> OptionSpec:
    """The :class:`OptionSpec` of a contract field."""
    return field.metadata[SPEC_KEY]


def fields_of(contract=None, group=None):
    """The contract's fields (of one group), in declaration order."""
    return [f for f in dataclasses.fields(contract or FlattenOptions) if group is None or spec_of(f).group == group]


def _fc(name, typ, group, **kw):
    return FreeCADProperty(name, typ, group, **kw)


@dataclasses.dataclass(frozen=True)
class FlattenOptions:
    """Every option of a flatten, validated on construction (:class:`InputError` naming the option).

    See each field's ``OptionSpec.doc`` (``spec_of(f).doc``) for its meaning; ``None``
    where allowed means "automatic".
    """

    # solver: rreo_core.solver.flatten
    theta: float = option(0.7, "load weight / damping of eq. (11); the paper uses 0.6-0.8", group="solver",
                          kind="real", low=0.0, high=1.0, low_open=True,
                          freecad=_fc("Theta", "App::PropertyFloat", "Solver", decimals=3))
    nu: float = option(0.3, "Poisson's ratio (plane stress): 0 is ARAP, towards 1 keeps areas, towards -1 "
                       "keeps angles (LSCM's side); 0.3 is sheet steel", group="solver", kind="real", low=-1.0,
                       low_open=True, high=1.0, high_open=True,
                       freecad=_fc("PoissonRatio", "App::PropertyFloat", "Solver", decimals=3))
    # relative to the part size sqrt(area): scale-free and invariant under rigid motions, so a fine
    # mesh is not held to a tighter absolute accuracy than a coarse one; 1e-9 of a 1 m part is 1 nm
    tol: float = option(1e-9, "step tolerance: stop when the RMS nodal step / sqrt(part area) is below it",
                        group="solver", kind="real", low=0.0, low_open=True,
                        freecad=_fc("Tolerance", "App::PropertyFloat", "Solver", decimals=12))
    max_iter: int = option(300, "iteration cap", group="solver", kind="count", low=0,
                           freecad=_fc("MaxIterations", "App::PropertyInteger", "Solver"))
    init: str = option("auto", "initial map: lscm, floater (the paper's), projection (onto the average plane); "
                       "auto = projection if free of folds and of walls steeper than about 45 degrees, else LSCM, else Floater", group="solver", kind="choice",
                       choices=("auto", "lscm", "floater", "projection"),
                       freecad=_fc("InitialMap", "App::PropertyEnumeration", "Solver"))
    mode: str = option("fast", "solver policy: fast, or paper (re-factorise K every iteration); same answer",
                       group="solver", kind="choice", choices=("fast", "paper"),
                       freecad=_fc("SolverMode", "App::PropertyEnumeration", "Solver"))
    area_strain: str = option("linear", "area change of an element: linear (the paper: the trace of the linear "
                              "strain) or exact (its true relative area change: the blank keeps the surface's "
                              "area, lower area distortion at the same angle error)", group="solver",
                              kind="choice", choices=("linear", "exact"),
                              freecad=_fc("AreaStrain", "App::PropertyEnumeration", "Solver"))
    stiffness: str = option("current", "element stiffness of the forces: current (the paper: the strain measured "
                            "on the flat element) or rest (on the 3D element, rotated by its deformation gradient's "
                            "polar rotation: nu 0 is then ARAP's map, nu -> -1 LSCM's)", group="solver",
                            kind="choice", choices=("current", "rest"),
                            freecad=_fc("ElementStiffness", "App::PropertyEnumeration", "Solver"))
    # meshing of CAD faces: rreo_core.cad.mesh_faces and the FreeCAD adapter
    element: str = option("tri", "element type of CAD faces: tri (OCC tessellation) or quad (needs gmsh)",
                          group="mesh", kind="choice", choices=("tri", "quad"),
                          freecad=_fc("ElementType", "App::PropertyEnumeration", "Mesh",
                                      labels={"tri": "Triangles", "quad": "Quads"}))
    size: Optional[float] = option(None, "target element size of CAD faces (default: the tessellation's own)",
                                   group="mesh", kind="real", low=0.0, low_open=True, optional=True, unit="mm",
                                   freecad=_fc("ElementSize", "App::PropertyLength", "Mesh", decimals=3, none_as=0.0))
    linear_deflection: Optional[float] = option(None, "chord deflection of the CAD tessellation (default: from "
                                                "the part's size)", group="mesh", kind="real", low=0.0,
                                                low_open=True, optional=True, unit="mm",
                                                freecad=_fc("Deflection", "App::PropertyLength", "Mesh",
                                                            decimals=4, none_as=0.0))
    angular_deflection: Optional[float] = option(None, "angular deflection of the CAD tessellation (default: the mesher's own)",
                                                 group="mesh", kind="real", low=0.0, high=math.pi, low_open=True,
                                                 high_open=True, optional=True, unit="rad")
    seams: str = option("auto", "seams: auto cuts those of developable CAD faces, then opens any surface that is "
                        "still no disk (a tube, a closed or higher-genus surface) along the cheapest cut graph; cut "
                        "opens every CAD seam, then the same; weld keeps the CAD seams and opens nothing; none opens "
                        "nothing; or the mesh edges to cut as vertex-id pairs 'a-b,c-d', or the B-rep edges of CAD "
                        "input to cut as 'Edge12,Edge13' (then only those)", group="mesh", kind="choice",
                        choices=("auto", "cut", "weld", "none"),
                        pattern=(f"(?:{SEAM_EDGES_PATTERN})|(?:{SEAM_BREP_PATTERN})",
                                 "mesh edges 'a-b,c-d' or B-rep edges 'Edge12,Edge13'"),
                        freecad=_fc("Seams", "App::PropertyEnumeration", "Mesh"))
    max_elements: int = option(200_000, "element cap of the default CAD tessellation: a coarser chord deflection "
                               "is chosen above it (an explicit --linear-deflection is not capped)", group="mesh",
                               kind="count", low=1, freecad=_fc("MaxElements", "App::PropertyInteger", "Mesh"))
    # input: rreo_core.blank.develop
    units: str = option("mm", "length unit of a mesh file's coordinates; CAD files carry their own units",
                        group="input", kind="choice", choices=tuple(sorted(UNITS)), cadquery=False)
    units_scale: Optional[float] = option(None, "factor from the input's length unit to mm (default: that of "
                                          "units)", group="input", kind="real", low=0.0, low_open=True,
                                          optional=True, cadquery=False)
    repair: Optional[bool] = option(None, "weld, drop degenerate elements and orient the mesh first (default: "
                                    "mesh files yes, CAD meshes no, their seams are cut on purpose)",
                                    group="input", kind="flag", optional=True)
    mark_tolerance: Optional[float] = option(None, "largest distance of a mark's points from the surface (default "
                                             "0.05 mm, plus the tessellation's deviation in the CAD path)",
                                             group="input", kind="real", low=0.0, low_open=True, optional=True,
                                             unit="mm")
    # output: rreo_core.blank.Blank.to_dxf and the certificate
    tolerance: Optional[float] = option(None, "chord deviation allowed when simplifying DXF loops (default "
                                        "0.01 mm, or 1e-3 x the blank's size for parts smaller than that allows)",
                                        group="output", kind="real", low=0.0, optional=True, unit="mm",
                                        cadquery=False)
    dxf_version: str = option("R2000", "DXF version", group="output", kind="choice", choices=("R2000", "R12"),
                              cadquery=False)
    labels: bool = option(False, "write part labels on layer MARK", group="output", kind="flag", cadquery=False)
    geometry: str = option("arcs", "loops of the DXF / SVG: lines, arcs and circles within the tolerance, or the "
                           "dense polyline", group="output", kind="choice", choices=("arcs", "polyline"),
                           cadquery=False)
    max_strain: Optional[float] = option(None, "strain limit: relief cuts from the boundary into the most strained "
                                         "region until the max |area strain| is at most this fraction (default: no "
                                         "relief cuts)", group="output", kind="real", low=0.0, low_open=True,
                                         optional=True, freecad=_fc("MaxStrain", "App::PropertyFloat", "Solver",
                                                                    decimals=4, none_as=0.0))
    kerf: Optional[float] = option(None, "width of the cutting beam: the lips of a relief cut stay at least this far "
                                   "apart away from its tip (default: no such condition)", group="output", kind="real",
                                   low=0.0, low_open=True, optional=True, unit="mm",
                                   freecad=_fc("Kerf", "App::PropertyLength", "Outline", decimals=3, none_as=0.0))
    max_cuts: int = option(40, "at most this many relief cuts under max_strain (seams not counted)", group="output",
                           kind="count", low=1, freecad=_fc("MaxCuts", "App::PropertyInteger", "Solver"))
    max_cut_seconds: Optional[float] = option(None, "time budget of the relief cuts' trials: after it the cuts "
                                              "found so far are kept (default: none)", group="output",
                                              kind="real", low=0.0, low_open=True, optional=True, unit="s",
                                              freecad=_fc("MaxCutSeconds", "App::PropertyFloat", "Solver",
                                                          decimals=1, none_as=0.0))
    strain_radius: Optional[float] = option(None, "radius of the disc the max |area strain| is averaged over around "
                                            "each element, area-weighted, so that it does not grow as the elements "
                                            "shrink (default: the sheet thickness if known, else 2 % of the part's "
                                            "diagonal)", group="output", kind="real", low=0.0, low_open=True,
                                            optional=True, unit="mm",
                                            freecad=_fc("StrainRadius", "App::PropertyLength", "Solver", decimals=3,
                                                        none_as=0.0))
    force: bool = option(False, "keep (and write) a blank that fails its quality check; the CLI still exits 3",
                         group="output", kind="flag", freecad=_fc("Force", "App::PropertyBool", "Solver"))
    # sheet: rreo_core.thickness (meshes) and rreo_core.cad.thickness (CAD faces)
    thickness: Optional[float] = option(None, "sheet thickness: develop the neutral surface instead of the given "
                                        "face; auto measures it on the solid the faces belong to (default: none, "
                                        "the face itself is developed)", group="sheet", kind="real", low=0.0,
                                        low_open=True, optional=True, unit="mm", words=("auto",),
                                        freecad=_fc("Thickness", "App::PropertyLength", "Solver", decimals=3,
                                                    none_as=0.0))
    # 0.5, the mid-surface, is the neutral surface of elastic bending and of the gentle curvature
    # (R/t > 5) of formed panels; tight press-brake bends (R/t < 2) sit at 0.3-0.45
    k_factor: float = option(0.5, "K factor: the neutral surface's distance from the inner side of a bend, in "
                             "thicknesses (0.5 the middle of the sheet; 0.3 to 0.45 for tight bends, R/t < 2)", group="sheet",
                             kind="real", low=0.0, high=1.0,
                             freecad=_fc("KFactor", "App::PropertyFloat", "Solver", decimals=3))
    side: str = option("auto", "which side of the sheet the surface is: inner or outer (of its bends), or already "
                       "the neutral surface; auto: the faces of a solid know it, a mesh or shell must say",
                       group="sheet", kind="choice", choices=("auto", "inner", "outer", "neutral"),
                       freecad=_fc("Side", "App::PropertyEnumeration", "Solver"))

    def __post_init__(self):
        for f in dataclasses.fields(self):  # one per option
            value, why = spec_of(f).parse(getattr(self, f.name))
            if why:
                raise InputError(f"{f.name} {why} ({f.name}: {spec_of(f).title})")
            object.__setattr__(self, f.name, value)
        if self.units_scale is not None and self.units != "mm" and self.units_scale != UNITS[self.units]:
            raise InputError(f"units={self.units!r} and units_scale={self.units_scale!r} disagree: give one of them")

    @classmethod
    def build(cls, base=None, *, allowed=None, **changes):
        """``base`` (a FlattenOptions or None) with ``changes``, validated.

        Parameters
        ----------
        allowed : iterable of str, optional
            The names a front end accepts (default: every field).

        Raises
        ------
        InputError
            An unknown name (the message lists the valid ones) or a bad value.
        """
        names = [f.name for f in dataclasses.fields(cls)] if allowed is None else list(allowed)
        unknown = [k for k in changes if k not in names]
        if unknown:
            raise InputError(f"unknown option{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}: "
                             f"valid options are {', '.join(names)}")
        if base is None:
            return cls(**changes)
        if not isinstance(base, cls):
            raise InputError(f"options must be a {cls.__name__}, got {type(base).__name__}")
        return dataclasses.replace(base, **changes)

    def to_dict(self) -> dict:
        """Every option by name (JSON-ready: numbers, strings, bools, None)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def group(self, name: str) -> dict:
        """The options of one group (:data:`GROUPS`) by name."""
        return {f.name: getattr(self, f.name) for f in fields_of(type(self), name)}

    def solver_kwargs(self) -> dict:
        """The keyword arguments of :func:`rreo_core.solver.flatten`."""
        return self.group("solver")

    def mesh_kwargs(self) -> dict:
        """The keyword arguments of :func:`rreo_core.cad.mesh_faces`."""
        kw = self.group("mesh")
        if re.fullmatch(SEAM_BREP_PATTERN, kw["seams"]):  # the user's B-rep edges, and no other seam
            kw["cut_edges"] = [int(k) for k in re.findall(r"\d+", kw["seams"])]
        if kw["seams"] not in SEAM_CHOICES_CAD:  # none, or mesh edges: no CAD seam is cut
            kw["seams"] = "weld"
        return kw

    def sheet_kwargs(self) -> dict:
        """``thickness``, ``k_factor`` and ``side``: the neutral-surface offset (:mod:`rreo_core.thickness`)."""
        return self.group("sheet")

    @property
    def scale(self) -> float:
        """Factor from the input's length unit to millimetres."""
        return UNITS[self.units] if self.units_scale is None else self.units_scale


#: Every default, e.g. ``DEFAULTS.max_iter`` for signatures that spell the solver's keywords.
DEFAULTS = FlattenOptions()


def cadquery_keywords(contract=None):
    """Names ``rreo_core.cad.cadquery.flatten_faces`` accepts as options."""
    return [f.name for f in fields_of(contract) if spec_of(f).cadquery]


def freecad_fields(contract=None):
    """[(field, FreeCADProperty)] of the options a FreeCAD ``FlatBlank`` holds."""
    return [(f, spec_of(f).freecad) for f in fields_of(contract) if spec_of(f).freecad is not None]

"""The option contract: one dataclass, every front end generated from it, one validation.

The FreeCAD side (FlatBlank properties are exactly the contract's FreeCAD fields, old
documents reopen) is tested inside freecadcmd: tests/freecad/test_headless.py.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import keyword
import math
from typing import Optional

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rreo_core import FlattenOptions, InputError, flatten
from rreo_core.blank import develop
from rreo_core.cad.cadquery import flatten_faces
from rreo_core.cli import add_flatten_arguments, build_parser, main, options_from_args
from rreo_core.options import DEFAULTS, GROUPS, UNITS, cadquery_keywords, fields_of, freecad_fields, option, spec_of
from surfaces import cylinder_patch, procrustes_error

FIELDS = fields_of()
#: The FlatBlank property names saved documents hold: they must stay.
LEGACY_FREECAD = {"ElementType", "ElementSize", "Deflection", "Theta", "PoissonRatio", "Tolerance", "MaxIterations",
                  "InitialMap", "SolverMode", "Force"}


def flatten_help(capsys):
    assert main(["flatten", "--help"]) == 0
    return " ".join(capsys.readouterr().out.split())


# ----------------------------------------------------------------------------- generated front ends
@pytest.mark.parametrize("f", FIELDS, ids=[f.name for f in FIELDS])
def test_every_field_has_a_doc_line_a_group_and_a_valid_default(f):
    spec = spec_of(f)
    assert spec.doc and "\n" not in spec.doc and spec.doc == spec.doc.strip()
    assert spec.group in GROUPS
    assert spec.kind in ("real", "count", "choice", "flag")
    assert spec.parse(f.default) == (f.default, None)
    if spec.kind == "choice":
        assert f.default in spec.choices


def test_every_field_is_a_flag_of_rreo_flatten_with_its_doc_and_default(capsys):
    text = flatten_help(capsys)
    parsed = build_parser().parse_args(["flatten", "x.obj"])
    for f in FIELDS:  # one per option
        flag = "--" + f.name.replace("_", "-")
        assert flag in text and " ".join(spec_of(f).doc.split()) in text, f.name
        assert getattr(parsed, f.name) == f.default
        if spec_of(f).kind == "choice":
            assert "{" + ",".join(spec_of(f).choices) + ("}" if spec_of(f).pattern is None else ",") in text
    assert options_from_args(parsed) == FlattenOptions()


def test_existing_flags_keep_their_names(capsys):
    text = flatten_help(capsys)
    for old in ("--nu", "--theta", "--tol", "--max-iter", "--init", "--mode", "--units", "--tolerance", "--dxf-version",
                "--labels", "--force", "--element", "--size", "--linear-deflection", "--angular-deflection", "--faces",
                "-o", "--json", "--mesh-out", "--surface-out", "--report", "--quiet"):
        assert f"{old} " in text or f"{old}," in text or f"{old}]" in text, old


def test_every_solver_and_meshing_option_is_a_cadquery_keyword():
    kw = set(cadquery_keywords())
    assert {f.name for f in FIELDS if spec_of(f).group in ("solver", "mesh")} <= kw
    assert {"repair", "force"} <= kw
    assert kw <= {f.name for f in FIELDS}


def test_freecad_fields_keep_the_saved_property_names_and_cover_the_solver():
    props = [prop for _, prop in freecad_fields()]
    names = [p.name for p in props]
    assert len(set(names)) == len(names)
    assert LEGACY_FREECAD <= set(names)
    assert {f.name for f in fields_of(group="solver")} <= {f.name for f, _ in freecad_fields()}
    for f, prop in freecad_fields():  # a value survives the trip through its property
        assert prop.from_property(prop.to_property(f.default)) == f.default
        for c in spec_of(f).choices:
            assert prop.from_property(prop.to_property(c)) == c


def test_element_labels_of_saved_documents_map_to_the_contract():
    prop = dict((f.name, p) for f, p in freecad_fields())["element"]
    assert prop.to_property("tri") == "Triangles" and prop.from_property("Quads") == "quad"


# ----------------------------------------------------------------------------- one line in one file
IDENT = st.from_regex(r"[a-z][a-z_]{0,10}[a-z]", fullmatch=True).filter(
    lambda s: "__" not in s and not keyword.iskeyword(s))  # "as", "if" cannot be field names


@settings(max_examples=25, deadline=None)
@given(name=IDENT.filter(lambda s: s not in {f.name for f in FIELDS}), value=st.floats(0.001, 1e6),
       group=st.sampled_from(GROUPS))
def test_a_field_added_to_a_subclass_is_a_new_validated_flag(name, value, group):
    extra = dataclasses.make_dataclass(
        "Extra",
        [(name, Optional[float], option(None, "a new option", group=group, kind="real", low=0.0, low_open=True,
                                        optional=True, unit="mm"))],
        bases=(FlattenOptions,), frozen=True)
    p = argparse.ArgumentParser(exit_on_error=False)
    add_flatten_arguments(p, extra)
    flag = "--" + name.replace("_", "-")
    assert flag in p.format_help()
    o = options_from_args(p.parse_args([flag, repr(value)]), extra)
    assert getattr(o, name) == value and o.theta == DEFAULTS.theta
    assert getattr(options_from_args(p.parse_args([]), extra), name) is None
    with pytest.raises(argparse.ArgumentError, match="positive"):
        p.parse_args([flag, "-1"])
    with pytest.raises(InputError, match=name):
        extra(**{name: -value})


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "name, value",
    [
        ("max_iter", 2.5), ("max_iter", True), ("max_iter", -1), ("max_iter", "300"), ("max_iter", math.inf),
        ("nu", "0.3"), ("nu", 1.0), ("nu", -1.0), ("nu", math.nan), ("nu", np.bool_(False)),
        ("theta", complex(1, 0)), ("theta", 0.0), ("theta", 1.5), ("theta", math.nan), ("theta", None),
        ("tol", 0.0), ("tol", math.inf), ("tol", -1e-9),
        ("size", -1.0), ("size", 0.0), ("size", math.nan), ("linear_deflection", -0.01),
        ("angular_deflection", 4.0), ("angular_deflection", 0.0), ("units_scale", -1.0), ("units_scale", 0.0),
        ("tolerance", -1.0), ("tolerance", math.inf),
        ("init", "Projection"), ("init", None), ("mode", 1), ("element", "hex"), ("seams", "open"),
        ("units", "furlong"), ("dxf_version", "R14"),
        ("force", 1), ("force", "yes"), ("labels", None), ("repair", 0),
    ],
)
def test_bad_values_raise_input_error_naming_the_option_and_the_value(name, value):
    with pytest.raises(InputError) as info:
        FlattenOptions(**{name: value})
    msg = str(info.value)
    assert msg.startswith(name + " must be ")
    assert repr(value) in msg


def test_numbers_are_normalised_to_python_types():
    o = FlattenOptions(max_iter=np.int64(7), nu=np.float32(0.25), theta=1, size=np.float64(2.0),
                       force=np.bool_(True))
    assert type(o.max_iter) is int and type(o.nu) is float and type(o.theta) is float and type(o.size) is float
    assert o.force is True
    assert FlattenOptions(max_iter=300.0).max_iter == 300  # an integral float is a whole number


def test_units_and_their_scale():
    assert FlattenOptions(units="m").scale == UNITS["m"] == 1000.0
    assert FlattenOptions(units_scale=25.4).scale == 25.4
    assert FlattenOptions(units="in", units_scale=25.4).scale == 25.4
    with pytest.raises(InputError, match="units"):
        FlattenOptions(units="m", units_scale=2.0)


def test_options_are_frozen_and_survive_json():
    o = FlattenOptions(nu=0.45, init="projection", size=3.0, repair=False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.nu = 0.1
    assert FlattenOptions(**json.loads(json.dumps(o.to_dict(), allow_nan=False))) == o
    assert o.to_dict() == dataclasses.asdict(o)


def test_build_names_the_valid_options_for_an_unknown_one():
    with pytest.raises(InputError) as info:
        FlattenOptions.build(frobnicate=1)
    assert "frobnicate" in str(info.value) and "max_iter" in str(info.value)
    base = FlattenOptions(nu=0.4)
    assert FlattenOptions.build(base, theta=0.5) == FlattenOptions(nu=0.4, theta=0.5)


# ----------------------------------------------------------------------------- every front end validates
def test_flatten_validates_through_the_contract():
    mesh, _ = cylinder_patch("quad", nu=6, nv=3)
    for bad in (dict(max_iter=2.5), dict(max_iter=True), dict(nu="0.3"), dict(theta=complex(1, 0)),
                dict(init="nope"), dict(tol=math.nan)):
        with pytest.raises(InputError, match=next(iter(bad))):
            flatten(mesh, **bad)


def test_develop_takes_options_and_keyword_overrides():
    mesh, exact = cylinder_patch("quad", nu=8, nv=4)
    b = develop(mesh, options=FlattenOptions(nu=0.4, tol=1e-12), init="floater")
    assert b.options == FlattenOptions(nu=0.4, tol=1e-12, init="floater").to_dict()
    assert b.parts[0].result.options["init"] == "floater"
    err, _ = procrustes_error(b.parts[0].result.uv, exact)
    assert err < 1e-6 * np.ptp(exact, axis=0).max()
    with pytest.raises(InputError, match="valid options are"):
        develop(mesh, frobnicate=1)
    with pytest.raises(InputError, match="units_scale"):
        develop(mesh, units_scale=-1)


def test_cadquery_refuses_an_unknown_keyword_before_touching_the_shape():
    # the keyword check comes first, so it needs neither CadQuery nor a shape
    with pytest.raises(InputError) as info:
        flatten_faces(None, [1], linear_deflecton=0.1)
    msg = str(info.value)
    assert "linear_deflecton" in msg and "linear_deflection" in msg and "seams" in msg
    for not_cad in ("units", "dxf_version"):
        with pytest.raises(InputError, match=not_cad):
            flatten_faces(None, [1], **{not_cad: "mm"})
    with pytest.raises(InputError, match="max_iter"):
        flatten_faces(None, [1], max_iter=2.5)


# ----------------------------------------------------------------------------- the CLI
def test_cli_parser_accepts_init_projection():
    args = build_parser().parse_args(["flatten", "x.obj", "--init", "projection", "--max-iter", "40"])
    o = options_from_args(args)
    assert o == FlattenOptions(init="projection", max_iter=40)


def _obj(path, mesh):
    from rreo_core.formats.meshfiles import write_obj

    write_obj(path, mesh.vertices, mesh.triangles, mesh.quads)
    return str(path)


def test_cli_json_options_are_the_contract_of_the_flags(tmp_path, capsys):
    mesh, exact = cylinder_patch("tri", nu=8, nv=4)
    inp = _obj(tmp_path / "c.obj", mesh)
    js = tmp_path / "m.json"
    code = main(["flatten", inp, "--json", str(js), "--init", "projection", "--nu", "0.2", "--tol", "1e-12",
                 "--units", "cm", "--quiet"])
    assert code == 0, capsys.readouterr().err
    m = json.loads(js.read_text())
    assert m["options"] == FlattenOptions(init="projection", nu=0.2, tol=1e-12, units="cm").to_dict()
    assert m["area_3d"] == pytest.approx(100.0 * mesh.area(), rel=1e-9)  # read in cm, developed in mm
    assert m["area_2d"] == pytest.approx(m["area_3d"], rel=1e-9)  # a cylinder develops exactly


def test_explicit_projection_start_is_used():
    mesh, _ = cylinder_patch("tri", phi=1.0, nu=8, nv=4)  # a height field: the projection is a valid start
    assert flatten(mesh, init="projection").options["init"] == "projection"


def test_explicit_projection_on_a_surface_it_does_not_fit_falls_back_with_a_warning():
    mesh, _ = cylinder_patch("tri", phi=4.0, nu=16, nv=4)  # wraps past a half turn: the projection folds
    r = flatten(mesh, init="projection")
    assert r.options["init"] == "lscm" and any("projection start" in w for w in r.warnings)


@pytest.mark.parametrize(
    "opts, words",
    [
        (["--units-scale", "-1"], ["units-scale", "positive"]),
        (["--units-scale", "nan"], ["units-scale", "finite"]),
        (["--seams", "open"], ["seams", "open"]),
        (["--theta", "inf"], ["theta", "finite"]),
        (["--max-iter", "2.5"], ["max-iter", "2.5"]),
        (["--size", "1"], ["--size", "CAD"]),
        (["--seams", "cut"], ["--seams", "CAD"]),
        (["--units", "m", "--units-scale", "2"], ["units", "disagree"]),
    ],
)
def test_cli_refuses_bad_values_in_one_line(tmp_path, capsys, opts, words):
    mesh, _ = cylinder_patch("quad", nu=4, nv=2)
    inp = _obj(tmp_path / "c.obj", mesh)
    code = main(["flatten", inp, "-o", str(tmp_path / "b.dxf"), *opts])
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1
    for w in words:
        assert w in lines[0]
    assert not (tmp_path / "b.dxf").exists()

"""package.xml as FreeCAD's Addon Manager reads it, and the translations, checked without FreeCAD.

The structure of https://wiki.freecad.org/Package_Metadata (required tags, the workbench's class,
folder and icon), the licence matching pyproject.toml with its text in ``LICENSE``, a true
``pythonmin`` (the code parses with that grammar), and no Python dependency the Addon Manager
would pip-install with a numpy of its own beside FreeCAD's.  Translations: every string the code
marks is in ``rreo.ts`` and nothing else is, each language translates all of them with the same
placeholders, and each ``.qm`` holds its ``.ts`` (``tools/translations.sh`` regenerates them).
"""

import ast
import glob
import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import pytest

import rreo_core

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NS = {"p": "https://wiki.freecad.org/Package_Metadata"}
#: Python packages every FreeCAD ships: a dependency on them never makes the Addon Manager run pip.
SHIPPED_WITH_FREECAD = {"numpy"}
#: Source folders the add-on runs from inside FreeCAD, plus the shared engine.
CODE_DIRS = ["rreo_core", "freecad_workbench"]


@pytest.fixture(scope="module")
def package():
    return ET.parse(os.path.join(REPO, "package.xml")).getroot()


def _pyproject():
    with open(os.path.join(REPO, "pyproject.toml"), encoding="utf-8") as fh:
        return fh.read()


def test_root_and_required_tags(package):
    assert package.tag == "{%s}package" % NS["p"] and package.get("format") == "1"
    for tag in ("name", "description", "version", "maintainer", "license", "url", "icon", "content"):
        el = package.find(f"p:{tag}", NS)
        assert el is not None and (tag == "content" or el.text.strip()), f"package.xml lacks <{tag}>"
    assert package.find("p:version", NS).text == rreo_core.__version__
    assert re.fullmatch(r"\d{4}-\d\d-\d\d", package.find("p:date", NS).text)
    assert package.find("p:url[@type='repository']", NS) is not None


def test_no_placeholders(package):
    text = ET.tostring(package, encoding="unicode")
    for placeholder in ("example.org", "example.com", "TODO", "your name", "<repo>"):
        assert placeholder.lower() not in text.lower(), placeholder
    assert package.find("p:maintainer", NS).text == "rreo developers"


def test_licence_matches_pyproject_and_its_text_is_in_the_repository(package):
    lic = package.find("p:license", NS)
    declared = re.search(r'license\s*=\s*\{\s*text\s*=\s*"([^"]+)"', _pyproject()).group(1)
    assert lic.text == declared == "LGPL-2.1-or-later"
    with open(os.path.join(REPO, lic.get("file")), encoding="utf-8") as fh:
        text = fh.read()
    assert "GNU LESSER GENERAL PUBLIC LICENSE" in text and "Version 2.1, February 1999" in text
    assert "END OF TERMS AND CONDITIONS" in text  # the whole licence, not a pointer to it


def test_workbench_entry_points_at_the_real_class_folder_and_icons(package):
    (wb,) = package.findall("p:content/p:workbench", NS)
    classname = wb.find("p:classname", NS).text
    folder = os.path.join(REPO, wb.find("p:subdirectory", NS).text)
    with open(os.path.join(folder, "InitGui.py"), encoding="utf-8") as fh:
        init_gui = fh.read()
    assert re.search(rf"^class {classname}\(Gui\.Workbench\)", init_gui, flags=re.M)
    assert f"Gui.addWorkbench({classname}())" in init_gui
    for icon in [package.find("p:icon", NS).text, wb.find("p:icon", NS).text]:  # package and workbench icon
        with open(os.path.join(folder, icon), encoding="utf-8") as fh:
            assert ET.fromstring(fh.read()).tag.endswith("svg")


def test_pythonmin_is_pyproject_s_and_the_code_parses_with_that_grammar(package):
    (wb,) = package.findall("p:content/p:workbench", NS)
    pythonmin = wb.find("p:pythonmin", NS).text
    assert f'requires-python = ">={pythonmin}"' in _pyproject()
    version = tuple(int(x) for x in pythonmin.split("."))
    files = [os.path.join(REPO, n) for n in ("Init.py", "InitGui.py", "TestRreo.py", "TestRreoGui.py")]
    for d in CODE_DIRS:  # the add-on's own code and the engine it runs
        files += [os.path.join(r, f) for r, _, fs in os.walk(os.path.join(REPO, d)) for f in fs if f.endswith(".py")]
    for path in files:  # each source file
        with open(path, encoding="utf-8") as fh:
            ast.parse(fh.read(), path, feature_version=version)


def test_no_dependency_that_pip_would_install_beside_freecad_s_numpy(package):
    python_deps = {d.text for d in package.iter("{%s}depend" % NS["p"]) if d.get("type") == "python"}
    assert python_deps <= SHIPPED_WITH_FREECAD, python_deps
    # the Addon Manager also installs what these files list
    for name in ("requirements.txt", "metadata.txt"):
        assert not os.path.exists(os.path.join(REPO, name)), name


# ---------------------------------------------------------------------------------- translations
TRANSLATIONS = os.path.join(REPO, "freecad_workbench", "translations")
#: The functions whose (context, text) arguments lupdate collects.
MARKERS = {"translate", "QT_TRANSLATE_NOOP"}
#: Header of a compiled Qt translation (.qm).
QM_MAGIC = bytes.fromhex("3CB86418CAEF9C95CD211CBF60A1BDDD")
#: Placeholders of str.format and the menu accelerator, which a translation must keep.
PLACEHOLDER = re.compile(r"\{[^{}]*\}|&(?=\w)")


def _gui_sources():
    return [os.path.join(REPO, "InitGui.py")] + sorted(glob.glob(os.path.join(REPO, "freecad_workbench", "*.py")))


def _marked_in_code():
    """``{(context, text)}`` of every marker call with literal arguments, and the calls lupdate cannot read."""
    found, unreadable = set(), []
    for path in _gui_sources():  # each source file of the workbench
        with open(path, encoding="utf-8") as fh:
            tree = ast.parse(fh.read(), path)
        in_fstring = {id(n) for j in ast.walk(tree) if isinstance(j, ast.JoinedStr) for n in ast.walk(j)}
        for node in ast.walk(tree):  # every call of the file
            if not isinstance(node, ast.Call):
                continue
            name = getattr(node.func, "id", None) or getattr(node.func, "attr", None)
            if name not in MARKERS or len(node.args) != 2:
                continue
            ctx, text = node.args
            if isinstance(ctx, ast.Constant) and isinstance(text, ast.Constant):
                found.add((ctx.value, text.value))
                if id(node) in in_fstring:  # lupdate does not look inside f-strings
                    unreadable.append(f"{os.path.basename(path)}:{node.lineno} inside an f-string")
    return found, unreadable


def _ts_messages(path):
    """``{(context, source): (translation, type)}`` of a .ts file."""
    out = {}
    for ctx in ET.parse(path).getroot().iter("context"):  # each context
        name = ctx.find("name").text
        for m in ctx.iter("message"):  # each message of the context
            t = m.find("translation")
            out[(name, m.find("source").text)] = (t.text or "", t.get("type", ""))
    return out


def _languages():
    return sorted(glob.glob(os.path.join(TRANSLATIONS, "rreo_*.ts")))


def test_rreo_ts_holds_exactly_the_strings_the_code_marks():
    marked, unreadable = _marked_in_code()
    assert not unreadable, unreadable
    assert len(marked) > 30  # the commands, the panel's rows and messages, the workbench
    in_ts = set(_ts_messages(os.path.join(TRANSLATIONS, "rreo.ts")))
    assert marked - in_ts == set(), "not in rreo.ts: run bash tools/translations.sh"
    assert in_ts - marked == set(), "rreo.ts has strings the code no longer marks: run bash tools/translations.sh"


def test_every_task_panel_row_has_a_marked_label():
    from freecad_workbench.parameters import PARAMETERS

    with open(os.path.join(REPO, "freecad_workbench", "taskpanel.py"), encoding="utf-8") as fh:
        tree = ast.parse(fh.read())
    (labels,) = [n.value for n in ast.walk(tree) if isinstance(n, ast.Assign)
                 and getattr(n.targets[0], "id", None) == "LABELS"]
    keys = {k.value for k in labels.keys}
    marked = {v.args[1].value for v in labels.values if getattr(v.func, "id", None) == "QT_TRANSLATE_NOOP"}
    assert len(marked) == len(labels.values)  # every label goes through the marker
    missing = [p.name for p in PARAMETERS if p.name not in keys]
    assert not missing, f"add these properties to taskpanel.LABELS, then run bash tools/translations.sh: {missing}"


def test_each_language_translates_every_string_keeping_placeholders():
    source = _ts_messages(os.path.join(TRANSLATIONS, "rreo.ts"))
    assert _languages(), "no translation ships"
    for path in _languages():  # each language
        got = _ts_messages(path)
        assert set(got) == set(source), f"{path} is not merged with rreo.ts: run bash tools/translations.sh"
        for (ctx, text), (tr, kind) in got.items():  # each message
            assert tr and kind == "", (path, ctx, text, kind)  # translated, not unfinished or obsolete
            assert sorted(PLACEHOLDER.findall(tr)) == sorted(PLACEHOLDER.findall(text)), (path, text, tr)
            assert tr.count("\n") == text.count("\n"), (path, text)  # tooltips keep their lines


def test_each_qm_holds_its_translations():
    for path in _languages():  # each language
        with open(path[:-3] + ".qm", "rb") as fh:
            qm = fh.read()
        assert qm[:16] == QM_MAGIC
        for (ctx, text), (tr, _) in _ts_messages(path).items():  # .qm strings are UTF-16 big-endian
            if tr != text:  # lrelease leaves out a translation equal to its source
                assert tr.encode("utf-16-be") in qm, (path, text, tr)


@pytest.mark.skipif(shutil.which("lrelease") is None, reason="lrelease not installed (apt-get install qttools5-dev-tools)")
def test_each_qm_is_compiled_from_its_ts(tmp_path):
    for path in _languages():  # each language
        out = tmp_path / "x.qm"
        subprocess.run(["lrelease", "-silent", path, "-qm", str(out)], check=True)
        with open(path[:-3] + ".qm", "rb") as fh:
            assert fh.read() == out.read_bytes(), f"{path}: run bash tools/translations.sh"


def test_what_zero_means_in_the_panel_follows_the_contract_s_defaults():
    """ "(0 = auto)" where the contract chooses a value, "(0 = off)" where its default is none."""
    from freecad_workbench.parameters import ZERO_IS_OFF
    from rreo_core.options import freecad_fields, spec_of

    zero = {f.name: spec_of(f).doc for f, prop in freecad_fields() if prop.none_as == 0}
    assert ZERO_IS_OFF <= set(zero)
    says_none = {name for name, doc in zero.items() if re.search(r"\(default: no(ne)?\b", doc)}
    assert says_none == ZERO_IS_OFF, "parameters.ZERO_IS_OFF: the fields whose 0 switches something off"

"""package.xml as FreeCAD's Addon Manager reads it, checked without FreeCAD.

The structure of https://wiki.freecad.org/Package_Metadata (required tags, the workbench's class,
folder and icon), the licence matching pyproject.toml with its text in ``LICENSE``, a true
``pythonmin`` (the code parses with that grammar), and no Python dependency the Addon Manager
would pip-install with a numpy of its own beside FreeCAD's.
"""

import ast
import os
import re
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

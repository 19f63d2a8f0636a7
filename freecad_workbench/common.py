"""Helpers shared by the workbench's modules: icons, translation, recompute, error reporting,
and what the add-on can do in this FreeCAD (quads, DXF export).

It imports nothing of the workbench (and FreeCAD only inside the functions), so every other
module may import it without making an import circle.
"""

from __future__ import annotations

import functools
import importlib
import os
import shutil
import sys

ICON_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "icons")
WORKBENCH_ICON = os.path.join(ICON_DIR, "rreo_workbench.svg")
#: The add-on's Qt translations: ``rreo.ts`` (the source strings, ``tools/translations.sh``
#: regenerates it) and ``rreo_<language>.ts`` / ``.qm`` (FreeCAD loads ``*_<language>.qm``).
TRANSLATIONS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "translations")
#: Modules the quad path (``rreo_core.cad``: BREP -> gmsh) needs in FreeCAD's Python.
QUAD_MODULES = ("OCP", "gmsh")
#: What ezdxf needs besides numpy (which FreeCAD ships and must keep).
EZDXF_PACKAGES = ("ezdxf", "fonttools", "pyparsing", "typing_extensions")
#: FreeCAD's parameter group holding the last folder of a file dialog (shared by its own dialogs).
GENERAL_PREFERENCES = "User parameter:BaseApp/Preferences/General"


def icon(name: str) -> str:
    """Absolute path of ``icons/<name>.svg``."""
    return os.path.join(ICON_DIR, name + ".svg")


def QT_TRANSLATE_NOOP(context, text):  # noqa: N802  (Qt's name, found by lupdate)
    """Mark ``text`` for translation; FreeCAD translates it where it is shown (command texts)."""
    return text


def translate(context, text):
    """``text`` in the user's language (FreeCAD's translator; unchanged without one).

    Qt's argument order, so that ``lupdate`` collects ``translate("RREO", "...")`` calls.
    """
    import FreeCAD as App

    return App.Qt.translate(context, text)


def install_translations():
    """Load the add-on's translations into FreeCAD's, for the user's language (GUI only).

    FreeCAD's own way: the folder joins its language paths and ``updateLocale`` installs the
    ``*_<language>.qm`` files of every path for the language of its preferences.
    """
    import FreeCADGui as Gui

    Gui.addLanguagePath(TRANSLATIONS_DIR)
    Gui.updateLocale()


def recompute_blank(blank):
    """Recompute a blank and its document; raise the engine's error of that recompute.

    The blank solves first when its inputs changed (``prepare``: outside the document's
    recompute, so its progress can be cancelled), then the document recomputes with the
    cached result.  A failure is raised from the cache, never by solving again.
    """
    proxy = blank.Proxy
    if hasattr(proxy, "prepare"):
        proxy.prepare(blank)
    blank.Document.recompute()
    error = getattr(proxy, "last_error", None)
    if error is not None:
        raise error
    return blank


def report_error(title, exc, console=True):
    """Show an error in the report view and in a dialog (never only a console traceback).

    ``console=False`` for an error the report view has already (a blank reports its own
    failures once, when it solves).
    """
    import FreeCAD as App

    if console:
        App.Console.PrintError(f"{title}: {exc}\n")
    if App.GuiUp:
        import FreeCADGui as Gui
        from PySide import QtGui  # FreeCAD's shim: PySide2 or PySide6, widgets inside QtGui

        QtGui.QMessageBox.critical(Gui.getMainWindow(), title, str(exc))


def missing_modules(names):
    """``{name: reason}`` of the modules among ``names`` that do not import in this Python."""
    out = {}
    for name in names:  # one iteration per module
        try:
            importlib.import_module(name)
        except Exception as exc:  # ImportError, or a compiled module built for another Python
            out[name] = f"{type(exc).__name__}: {exc}"
    return out


@functools.lru_cache(maxsize=None)
def quads_unavailable():
    """Why quadrilateral elements cannot be made in this FreeCAD, or "" when they can.

    Quads come from rreo's CAD path (``rreo_core.cad``: gmsh through OCP), which FreeCAD's own
    Python rarely has; the answer is cached (the modules do not appear while FreeCAD runs).
    """
    missing = missing_modules(QUAD_MODULES)
    if not missing:
        return ""
    return (
        "Quads need OCP and gmsh in FreeCAD's Python, and "
        + ", ".join(f"{n} does not import ({why})" for n, why in missing.items())
        + ". Triangles only; or export the part as STEP and run `rreo flatten part.step --element quad`."
    )


def additional_packages_dir():
    """The folder FreeCAD adds to ``sys.path`` for the user's pip packages."""
    import FreeCAD as App

    return os.path.join(App.getUserAppDataDir(), "AdditionalPythonPackages")


def python_exe():
    """The Python interpreter of this FreeCAD (``sys.executable`` is FreeCAD itself), for pip commands.

    Wheels with compiled parts (fonttools) must match FreeCAD's Python: the interpreter beside
    FreeCAD's ``sys.prefix`` (``/usr/bin/python3`` on Debian, ``bin/python.exe`` in Windows builds).
    """
    for rel in (("bin", "python3"), ("bin", "python"), ("bin", "python.exe"), ("python.exe",)):  # 4 layouts
        path = os.path.join(sys.prefix, *rel)
        if os.path.isfile(path):
            return path
    return shutil.which("python3") or "python3"


def ezdxf_unavailable():
    """Why a DXF cannot be written here (ezdxf does not import, with the install command), or ""."""
    missing = missing_modules(["ezdxf"])
    if not missing:
        return ""
    return (
        f"DXF export needs the Python package ezdxf, which FreeCAD's Python cannot import "
        f"({missing['ezdxf']}). Install it without touching FreeCAD's numpy (Debian and Ubuntu: "
        f"apt-get install python3-ezdxf), then restart FreeCAD:\n"
        f'"{python_exe()}" -m pip install --no-deps --target "{additional_packages_dir()}" {" ".join(EZDXF_PACKAGES)}'
    )


def dialog_folder(doc):
    """Folder a file dialog for ``doc`` opens in: the document's own, else FreeCAD's last-used one."""
    import FreeCAD as App

    path = getattr(doc, "FileName", "") if doc is not None else ""
    if path and os.path.isdir(os.path.dirname(path)):
        return os.path.dirname(path)
    last = App.ParamGet(GENERAL_PREFERENCES).GetString("FileOpenSavePath")
    return last if last and os.path.isdir(last) else os.path.expanduser("~")


def remember_folder(path):
    """Make ``path``'s folder FreeCAD's last-used one (what its own file dialogs do)."""
    import FreeCAD as App

    App.ParamGet(GENERAL_PREFERENCES).SetString("FileOpenSavePath", os.path.dirname(os.path.abspath(path)))


def part_labels(names, outlines):
    """One DXF label per part of several blanks: the blank's name, numbered when it has several parts.

    Parameters
    ----------
    names : sequence of str
        Each blank's label.
    outlines : sequence of rreo_core.outline.Outline
        Each blank's outline; parts are counted as ``rreo_core.formats.dxf.write_dxf`` numbers them
        (by first appearance of ``(outline, loop.part)``).

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> one, two = NS(loops=[NS(part=0)]), NS(loops=[NS(part=0), NS(part=1), NS(part=0)])
    >>> part_labels(["Lid", "Side"], [one, two])
    ['Lid', 'Side 1/2', 'Side 2/2']
    """
    out = []
    for name, outline in zip(names, outlines):  # one iteration per blank
        k = len(dict.fromkeys(lp.part for lp in outline.loops))
        out.extend([str(name)] if k == 1 else [f"{name} {j + 1}/{k}" for j in range(k)])
    return out

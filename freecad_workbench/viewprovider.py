"""View provider of FlatBlank: icon, Sketch as a child, edit panel, optional strain colour map, marks."""

from __future__ import annotations

import numpy as np

from .common import icon

#: Percentile of |area strain| (over the elements) shown at full colour by default: a
#: symmetric scale from the data that a few needle elements do not set.
STRAIN_PERCENTILE = 99.0
#: Smallest full-colour strain of the automatic scale (an exact blank is not shown as noise).
MIN_STRAIN_LIMIT = 1e-6
#: The strain map lies this fraction of the blank's diagonal above the blank (below the Sketch).
STRAIN_LIFT_FRACTION = 5e-4


def strain_limit(strain, limit=0.0):
    """Full-colour strain of the symmetric scale: ``limit`` if positive, else from the data."""
    if limit and limit > 0:
        return float(limit)
    s = np.abs(np.asarray(strain, dtype=float))
    s = s[np.isfinite(s)]
    return max(float(np.percentile(s, STRAIN_PERCENTILE)) if len(s) else 0.0, MIN_STRAIN_LIMIT)


def strain_colours(strain, limit):
    """(m, 3) float RGB in [0, 1]: blue (-limit, shrunk) - white (exact) - red (+limit, stretched).

    Parameters
    ----------
    strain : (m,) float
        Area strain per element.
    limit : float
        Strain mapped to the full colour (both signs).
    """
    s = np.clip(np.nan_to_num(np.asarray(strain, dtype=float)) / limit, -1.0, 1.0)[:, None]
    white = np.ones(3)
    return np.where(s >= 0, white + s * (np.array([1.0, 0.0, 0.0]) - white), white - s * (np.array([0.0, 0.0, 1.0]) - white))


def strain_legend(limit):
    """The colour scale in words (report view, ``StrainLegend``, and under the blank in the 3D view)."""
    return f"area strain: blue {-100 * limit:.3g} % (shrunk) - white 0 - red +{100 * limit:.3g} % (stretched)"


#: The legend's text lies this fraction of the blank's size below its lower left corner.
LEGEND_GAP_FRACTION = 0.05
#: Colour of the legend's text (RGB 0-1), readable on FreeCAD's light and dark backgrounds.
LEGEND_COLOUR = (0.5, 0.0, 0.5)


def legend_node(text, at):
    """A coin separator with ``text`` as screen-aligned text at the 3D position ``at`` (the
    strain map's legend: its scale is seen where the colours are, not only in the report view)."""
    from pivy import coin

    sep = coin.SoSeparator()
    mat = coin.SoMaterial()
    mat.diffuseColor.setValue(*LEGEND_COLOUR)
    mat.emissiveColor.setValue(*LEGEND_COLOUR)  # unlit, the same from every side
    move = coin.SoTranslation()
    move.translation.setValue(*map(float, at))
    label = coin.SoText2()
    label.string.setValue(text)
    for node in (mat, move, label):
        sep.addChild(node)
    return sep


#: Colours of the marks drawn on the blank (RGB 0-1): bend lines blue, the lips of cuts orange,
#: other marks (feature edges, the user's curves, hole centres) green, as the DXF's layers part them.
MARK_COLOURS = {"bend": (0.1, 0.3, 0.95), "cut": (0.95, 0.45, 0.0)}
OTHER_MARK_COLOUR = (0.0, 0.6, 0.2)
#: Marks lie this fraction of the blank's diagonal above it (above the strain map, below the Sketch).
MARK_LIFT_FRACTION = 8e-4


def mark_lines(marks, lift):
    """The marks as coin data: ``(points (n, 3), vertices per line, colour per line)`` of the
    polylines, and ``(points (k, 3), colour per point)`` of the point marks."""
    lines = [m for m in marks if len(m.points) > 1]
    dots = [m for m in marks if len(m.points) == 1]

    def colour(m):
        return MARK_COLOURS.get(m.kind, OTHER_MARK_COLOUR)

    def lifted(p):
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        return np.column_stack([p, np.full(len(p), lift)])

    closed = [np.vstack([m.points, m.points[:1]]) if m.closed else m.points for m in lines]
    pts = lifted(np.vstack(closed)) if closed else np.zeros((0, 3))
    counts = [len(c) for c in closed]
    dot_pts = lifted(np.vstack([m.points for m in dots])) if dots else np.zeros((0, 3))
    return (pts, counts, [colour(m) for m in lines]), (dot_pts, [colour(m) for m in dots])


class ViewProviderFlatBlank:
    def __init__(self, vobj):
        vobj.Proxy = self
        self.ensure_properties(vobj)

    def ensure_properties(self, vobj):
        have = vobj.PropertiesList
        if "StrainColors" not in have:
            vobj.addProperty("App::PropertyBool", "StrainColors", "Blank", "Show the area strain of the flat mesh")
        if "StrainLimit" not in have:
            vobj.addProperty("App::PropertyFloat", "StrainLimit", "Blank",
                             f"Area strain in percent shown at full colour (both signs); 0 = the "
                             f"{STRAIN_PERCENTILE:g}th percentile of the blank's |strain|")
        if "StrainLegend" not in have:
            vobj.addProperty("App::PropertyString", "StrainLegend", "Blank", "The colour scale of the strain map")
        vobj.setEditorMode("StrainLegend", 1)

    def attach(self, vobj):
        from pivy import coin

        self.Object = vobj.Object
        self.ensure_properties(vobj)
        self.switch = coin.SoSwitch()
        self.switch.whichChild = -1
        vobj.RootNode.addChild(self.switch)
        self.marks_switch = coin.SoSwitch()
        self.marks_switch.whichChild = -1
        vobj.RootNode.addChild(self.marks_switch)

    def getIcon(self):
        return icon("FlatBlank")

    def claimChildren(self):
        sk = getattr(self.Object, "Sketch", None)
        return [sk] if sk is not None else []

    def updateData(self, obj, prop):
        if prop == "Shape":
            self.update_strain(obj.ViewObject)
            self.update_marks(obj.ViewObject)

    def _cleared(self, vobj, name):
        """The overlay switch ``name`` emptied (None before ``attach``) and the blank as shown
        from the last recompute (None when none is cached: the overlays never solve)."""
        sw = getattr(self, name, None)
        if sw is None:
            return None, None
        sw.removeAllChildren()
        proxy = vobj.Object.Proxy
        return sw, (proxy.loaded(vobj.Object) if hasattr(proxy, "loaded") else None)

    def update_marks(self, vobj):
        """Draw the blank's marks and the lips of its cuts over it, coloured by kind."""
        from pivy import coin

        from rreo_core.formats.dxf import cut_marks

        sw, blank = self._cleared(vobj, "marks_switch")
        if sw is None:
            return
        marks = [] if blank is None else list(blank.marks) + cut_marks(blank)
        if not marks:
            sw.whichChild = -1
            return
        x0, y0, x1, y1 = blank.outline.bounds()
        (pts, counts, colours), (dots, dot_colours) = mark_lines(marks, MARK_LIFT_FRACTION * float(np.hypot(x1 - x0, y1 - y0)))
        sep = coin.SoSeparator()
        style = coin.SoDrawStyle()
        style.lineWidth, style.pointSize = 2.0, 6.0
        sep.addChild(style)
        for p, n, c, shape in ((pts, counts, colours, coin.SoLineSet()), (dots, None, dot_colours, coin.SoPointSet())):
            if not len(p):
                continue
            coords = coin.SoCoordinate3()
            coords.point.setValues(0, len(p), p.tolist())
            mat = coin.SoMaterial()
            mat.diffuseColor.setValues(0, len(c), [list(x) for x in c])
            mat.emissiveColor.setValues(0, len(c), [list(x) for x in c])  # seen unlit, from any side
            bind = coin.SoMaterialBinding()
            # a line set's "face" is one polyline (its "part" is one segment): one colour per mark
            bind.value = coin.SoMaterialBinding.PER_FACE if n is not None else coin.SoMaterialBinding.PER_VERTEX
            if n is not None:
                shape.numVertices.setValues(0, len(n), [int(k) for k in n])
            for node in (coords, mat, bind, shape):
                sep.addChild(node)
        sw.addChild(sep)
        sw.whichChild = 0

    def onChanged(self, vobj, prop):
        if prop in ("StrainColors", "StrainLimit"):
            self.update_strain(vobj)

    def update_strain(self, vobj):
        """Rebuild the strain map from the last recompute (hidden when none is cached)."""
        from pivy import coin

        sw, blank = self._cleared(vobj, "switch")
        if sw is None:
            return
        if not getattr(vobj, "StrainColors", False) or blank is None:
            sw.whichChild = -1
            return
        strains = [p.result.area_strain for p in blank.parts]
        limit = strain_limit(np.concatenate(strains), getattr(vobj, "StrainLimit", 0) / 100.0)
        legend = strain_legend(limit)
        if vobj.StrainLegend != legend:
            vobj.StrainLegend = legend
            import FreeCAD as App

            App.Console.PrintMessage(f"RREO {vobj.Object.Label}: {legend}\n")
        x0, y0, x1, y1 = blank.outline.bounds()
        lift = STRAIN_LIFT_FRACTION * float(np.hypot(x1 - x0, y1 - y0))
        sep = coin.SoSeparator()
        sep.addChild(legend_node(legend, (x0, y0 - LEGEND_GAP_FRACTION * max(y1 - y0, x1 - x0), lift)))
        for part, strain in zip(blank.parts, strains):  # one iteration per part of the blank
            m = part.mesh.triangulated()
            uv = part.uv
            nt = len(part.mesh.triangles)
            # triangulated(): triangles first, then two triangles per quad
            tri_strain = np.concatenate([strain[:nt], np.repeat(strain[nt:], 2)])
            pts = np.column_stack([uv, np.full(len(uv), lift)])  # just above the face
            coords = coin.SoCoordinate3()
            coords.point.setValues(0, len(pts), np.nan_to_num(pts).tolist())
            mat = coin.SoMaterial()
            mat.diffuseColor.setValues(0, len(tri_strain), strain_colours(tri_strain, limit).tolist())
            bind = coin.SoMaterialBinding()
            bind.value = coin.SoMaterialBinding.PER_FACE
            faces = coin.SoIndexedFaceSet()
            idx = np.column_stack([m.triangles, -np.ones(len(m.triangles), dtype=np.int64)]).ravel()
            faces.coordIndex.setValues(0, len(idx), idx.tolist())
            for node in (coords, mat, bind, faces):
                sep.addChild(node)
        sw.addChild(sep)
        sw.whichChild = 0

    def setEdit(self, vobj, mode=0):
        if mode != 0:
            return None
        from .taskpanel import FlattenTaskPanel

        FlattenTaskPanel.start_edit(vobj.Object)
        return True

    def unsetEdit(self, vobj, mode=0):
        return None

    def doubleClicked(self, vobj):
        import FreeCADGui as Gui

        Gui.ActiveDocument.setEdit(vobj.Object, 0)
        return True

    def __getstate__(self):
        return None

    def __setstate__(self, state):
        return None

    dumps = __getstate__
    loads = __setstate__

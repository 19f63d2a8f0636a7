"""View provider of FlatBlank: icon, Sketch as a child, edit panel, optional strain colour map."""

from __future__ import annotations

import numpy as np

from .common import icon

#: Area strain (|A_flat/A_3d - 1|) shown at full colour by the strain map.
STRAIN_COLOUR_LIMIT = 0.01


def strain_colours(strain, limit=STRAIN_COLOUR_LIMIT):
    """(m, 3) float RGB in [0, 1]: blue (shrunk) - white (exact) - red (stretched).

    Parameters
    ----------
    strain : (m,) float
        Area strain per element.
    limit : float
        Strain mapped to the full colour.
    """
    s = np.clip(np.asarray(strain, dtype=float) / limit, -1.0, 1.0)[:, None]
    white = np.ones(3)
    return np.where(s >= 0, white + s * (np.array([1.0, 0.0, 0.0]) - white), white - s * (np.array([0.0, 0.0, 1.0]) - white))


class ViewProviderFlatBlank:
    def __init__(self, vobj):
        vobj.Proxy = self
        self.ensure_properties(vobj)

    def ensure_properties(self, vobj):
        if "StrainColors" not in vobj.PropertiesList:
            vobj.addProperty("App::PropertyBool", "StrainColors", "Blank", "Show the area strain of the flat mesh")

    def attach(self, vobj):
        from pivy import coin

        self.Object = vobj.Object
        self.ensure_properties(vobj)
        self.switch = coin.SoSwitch()
        self.switch.whichChild = -1
        vobj.RootNode.addChild(self.switch)

    def getIcon(self):
        return icon("FlatBlank")

    def claimChildren(self):
        sk = getattr(self.Object, "Sketch", None)
        return [sk] if sk is not None else []

    def updateData(self, obj, prop):
        if prop == "Shape":
            self.update_strain(obj.ViewObject)

    def onChanged(self, vobj, prop):
        if prop == "StrainColors":
            self.update_strain(vobj)

    def update_strain(self, vobj):
        """Rebuild the strain map from the last recompute (hidden when none is cached)."""
        from pivy import coin

        sw = getattr(self, "switch", None)
        if sw is None:
            return
        sw.removeAllChildren()
        blank = getattr(vobj.Object.Proxy, "last_blank", None)
        if not getattr(vobj, "StrainColors", False) or blank is None:
            sw.whichChild = -1
            return
        sep = coin.SoSeparator()
        for part in blank.parts:  # one iteration per part of the blank
            m = part.mesh.triangulated()
            uv = part.uv
            nq = len(part.mesh.quads)
            strain = part.result.area_strain
            # triangulated(): triangles first, then two triangles per quad
            tri_strain = np.concatenate([strain[: len(part.mesh.triangles)], np.repeat(strain[len(part.mesh.triangles):], 2)]) if nq else strain
            pts = np.column_stack([uv, np.full(len(uv), 1e-3)])  # just above the face
            coords = coin.SoCoordinate3()
            coords.point.setValues(0, len(pts), pts.tolist())
            mat = coin.SoMaterial()
            mat.diffuseColor.setValues(0, len(tri_strain), strain_colours(tri_strain).tolist())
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

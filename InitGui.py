# FreeCAD exec's this file (no reliable __file__): keep it tiny, the real code lives in
# the freecad_workbench package, imported inside Initialize().
import FreeCAD
import FreeCADGui as Gui

# the GUI tests (TestRreoGui.py beside this file) join the headless ones registered in Init.py
FreeCAD.__unit_test__ += ["TestRreoGui"]

# before the texts below are translated: the workbench's name is read once, at start-up
from freecad_workbench.common import install_translations  # noqa: E402  (common imports no FreeCAD at module level)

install_translations()


class RreoWorkbench(Gui.Workbench):
    """rreo: develop sheet-metal blanks from selected faces."""

    MenuText = FreeCAD.Qt.translate("Workbench", "RREO Blanks")
    ToolTip = FreeCAD.Qt.translate(
        "Workbench", "Flatten selected faces into a parametric sheet-metal blank (RR/EO solver), Sketch and DXF"
    )

    def __init__(self):
        import freecad_workbench

        self.__class__.Icon = freecad_workbench.WORKBENCH_ICON

    def Initialize(self):
        from freecad_workbench import commands

        commands.register()
        self.appendToolbar(commands.TOOLBAR, commands.COMMAND_NAMES)
        self.appendMenu(commands.MENU, commands.COMMAND_NAMES)

    def ContextMenu(self, recipient):
        # right click in the 3D view or the tree: the commands that apply to the selection
        from freecad_workbench import commands

        names = commands.context_commands()
        if names:
            self.appendContextMenu("", ["Separator"] + names)

    def GetClassName(self):
        return "Gui::PythonWorkbench"


Gui.addWorkbench(RreoWorkbench())

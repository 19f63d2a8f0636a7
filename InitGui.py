# FreeCAD exec's this file (no reliable __file__): keep it tiny, the real code lives in
# the freecad_workbench package, imported inside Initialize().
import FreeCADGui as Gui


class RreoWorkbench(Gui.Workbench):
    """rreo: develop sheet-metal blanks from selected faces."""

    MenuText = "RREO Blanks"
    ToolTip = "Flatten selected faces into a parametric sheet-metal blank (RR/EO solver), Sketch and DXF"

    def __init__(self):
        import freecad_workbench

        self.__class__.Icon = freecad_workbench.WORKBENCH_ICON

    def Initialize(self):
        from freecad_workbench import commands

        commands.register()
        self.appendToolbar("RREO", commands.COMMAND_NAMES)
        self.appendMenu("&RREO", commands.COMMAND_NAMES)

    def GetClassName(self):
        return "Gui::PythonWorkbench"


Gui.addWorkbench(RreoWorkbench())

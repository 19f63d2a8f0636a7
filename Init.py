# FreeCAD runs this file at start-up, headless too: register the add-on's own tests, so that
# `freecadcmd -t TestRreo` runs them (TestRreo.py beside this file).
import FreeCAD

FreeCAD.__unit_test__ += ["TestRreo"]

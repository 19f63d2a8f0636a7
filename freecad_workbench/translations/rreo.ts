<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE TS><TS version="1.1">
<context>
    <name>RREO</name>
    <message>
        <location filename="taskpanel.py" line="273"/>
        <source>Flatten faces</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="72"/>
        <source>select one or more faces first</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="99"/>
        <source>Export blank to DXF</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="107"/>
        <source>DXF drawing (*.dxf)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="119"/>
        <source>RREO: wrote {path}: {outer} outer and {inner} inner loops, area {area:.2f} mm^2</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="150"/>
        <source>Map sketch back to 3D</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="152"/>
        <source>select one flat blank and one sketch drawn on it</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="159"/>
        <source>RREO: mapped {sketch} onto the 3D faces as {feat}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="39"/>
        <source>Theta</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="40"/>
        <source>Poisson ratio</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="41"/>
        <source>Tolerance</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="42"/>
        <source>Max iterations</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="43"/>
        <source>Initial map</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="44"/>
        <source>Solver mode</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="45"/>
        <source>Element type</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="46"/>
        <source>Element size</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="47"/>
        <source>Deflection</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="48"/>
        <source>Seams</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="49"/>
        <source>Max elements</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="50"/>
        <source>Max strain</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="51"/>
        <source>Kerf</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="52"/>
        <source>Force</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="53"/>
        <source>Thickness</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="54"/>
        <source>K factor</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="55"/>
        <source>Side</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="56"/>
        <source>Outline mode</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="57"/>
        <source>Outline tolerance</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="82"/>
        <source>(0 = auto)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="170"/>
        <source>Edit blank</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="182"/>
        <source>Preview</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="255"/>
        <source>Press Preview to compute the blank.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="260"/>
        <source>{elements} elements, {iterations} iterations ({reason})</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="262"/>
        <source>blank {width:.2f} x {height:.2f} mm, area {area:.2f} mm^2 (surface {surface:.2f})</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="265"/>
        <source>area distortion {area}, angle distortion {angle}, max area strain {strain}, flipped {flipped}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="246"/>
        <source>Error</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>RREO_ExportDXF</name>
    <message>
        <location filename="commands.py" line="83"/>
        <source>Export blank to DXF</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="89"/>
        <source>Write the selected blank(s) to one DXF file: millimetres, closed polylines on CUT_OUTER / CUT_INNER; several blanks side by side, each labelled on layer MARK. Needs ezdxf.</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>RREO_Flatten</name>
    <message>
        <location filename="commands.py" line="52"/>
        <source>Flatten faces</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="59"/>
        <source>Develop the selected faces into a parametric flat blank with its Sketch.
Select one or more faces (Ctrl+click, several objects are fine), then set the mesh and solver parameters in the task panel.</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>RREO_MapSketchBack</name>
    <message>
        <location filename="commands.py" line="129"/>
        <source>Map sketch back to 3D</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="135"/>
        <source>Map a sketch drawn on a flat blank back onto its 3D faces (trim lines designed in the flat).
Select one flat blank and one sketch.</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>Workbench</name>
    <message>
        <location filename="InitGui.py" line="19"/>
        <source>RREO Blanks</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="InitGui.py" line="23"/>
        <source>Flatten selected faces into a parametric sheet-metal blank (RR/EO solver), Sketch and DXF</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="18"/>
        <source>&amp;RREO</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="commands.py" line="21"/>
        <source>RREO</source>
        <translation type="unfinished"></translation>
    </message>
</context>
</TS>

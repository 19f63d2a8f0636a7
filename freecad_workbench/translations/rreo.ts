<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE TS>
<TS version="2.1">
<context>
    <name>RREO</name>
    <message>
        <source>Flatten faces</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>select one or more faces first</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Export blank to DXF</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>DXF drawing (*.dxf)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>RREO: wrote {path}: {outer} outer and {inner} inner loops, area {area:.2f} mm^2</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Map sketch back to 3D</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>select one flat blank and one sketch drawn on it</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>RREO: mapped {sketch} onto the 3D faces as {feat}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Theta</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Poisson ratio</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Tolerance</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Max iterations</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Initial map</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Solver mode</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Element type</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Element size</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Deflection</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Seams</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Max elements</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Max strain</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Kerf</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Force</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Thickness</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>K factor</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Side</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Outline mode</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Outline tolerance</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>(0 = auto)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Edit blank</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Preview</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Press Preview to compute the blank.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>{elements} elements, {iterations} iterations ({reason})</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>blank {width:.2f} x {height:.2f} mm, area {area:.2f} mm^2 (surface {surface:.2f})</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>area distortion {area}, angle distortion {angle}, max area strain {strain}, flipped {flipped}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Error</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>No blank: the error is shown at the top.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>(0 = off)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Area strain</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Max cuts</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Cut time limit</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Seam edges</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Use selected edges</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Select edges of the part in the 3D view (Ctrl+click for several), then press this: the blank is cut open along them</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Clear</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>none (the Seams rule)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Select one or more edges of the part in the 3D view first.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Strain radius</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Element stiffness</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>RREO_ExportDXF</name>
    <message>
        <source>Export blank to DXF</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Write the selected blank(s) to one DXF file: millimetres, closed polylines on CUT_OUTER / CUT_INNER; several blanks side by side, each labelled on layer MARK. Needs ezdxf.</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>RREO_Flatten</name>
    <message>
        <source>Flatten faces</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Develop the selected faces into a parametric flat blank with its Sketch.
Select one or more faces (Ctrl+click, several objects are fine), then set the mesh and solver parameters in the task panel. Edges selected with the faces are the seams the blank is cut open along.</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>RREO_MapSketchBack</name>
    <message>
        <source>Map sketch back to 3D</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Map a sketch drawn on a flat blank back onto its 3D faces (trim lines designed in the flat).
Select one flat blank and one sketch.</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>Workbench</name>
    <message>
        <source>RREO Blanks</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>Flatten selected faces into a parametric sheet-metal blank (RR/EO solver), Sketch and DXF</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>&amp;RREO</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <source>RREO</source>
        <translation type="unfinished"></translation>
    </message>
</context>
</TS>

<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE TS><TS version="1.1" language="de_DE">
<context>
    <name>RREO</name>
    <message>
        <location filename="taskpanel.py" line="273"/>
        <source>Flatten faces</source>
        <translation>Flächen abwickeln</translation>
    </message>
    <message>
        <location filename="commands.py" line="72"/>
        <source>select one or more faces first</source>
        <translation>zuerst eine oder mehrere Flächen auswählen</translation>
    </message>
    <message>
        <location filename="commands.py" line="99"/>
        <source>Export blank to DXF</source>
        <translation>Zuschnitt als DXF exportieren</translation>
    </message>
    <message>
        <location filename="commands.py" line="107"/>
        <source>DXF drawing (*.dxf)</source>
        <translation>DXF-Zeichnung (*.dxf)</translation>
    </message>
    <message>
        <location filename="commands.py" line="119"/>
        <source>RREO: wrote {path}: {outer} outer and {inner} inner loops, area {area:.2f} mm^2</source>
        <translation>RREO: {path} geschrieben: {outer} äußere und {inner} innere Konturen, Fläche {area:.2f} mm^2</translation>
    </message>
    <message>
        <location filename="commands.py" line="150"/>
        <source>Map sketch back to 3D</source>
        <translation>Skizze auf 3D zurückübertragen</translation>
    </message>
    <message>
        <location filename="commands.py" line="152"/>
        <source>select one flat blank and one sketch drawn on it</source>
        <translation>einen flachen Zuschnitt und eine darauf gezeichnete Skizze auswählen</translation>
    </message>
    <message>
        <location filename="commands.py" line="159"/>
        <source>RREO: mapped {sketch} onto the 3D faces as {feat}</source>
        <translation>RREO: {sketch} als {feat} auf die 3D-Flächen übertragen</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="39"/>
        <source>Theta</source>
        <translation>Theta</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="40"/>
        <source>Poisson ratio</source>
        <translation>Poissonzahl</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="41"/>
        <source>Tolerance</source>
        <translation>Toleranz</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="42"/>
        <source>Max iterations</source>
        <translation>Max. Iterationen</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="43"/>
        <source>Initial map</source>
        <translation>Startabbildung</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="44"/>
        <source>Solver mode</source>
        <translation>Lösermodus</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="45"/>
        <source>Element type</source>
        <translation>Elementtyp</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="46"/>
        <source>Element size</source>
        <translation>Elementgröße</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="47"/>
        <source>Deflection</source>
        <translation>Sehnenabweichung</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="48"/>
        <source>Seams</source>
        <translation>Nähte</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="49"/>
        <source>Max elements</source>
        <translation>Max. Elemente</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="50"/>
        <source>Max strain</source>
        <translation>Max. Dehnung</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="51"/>
        <source>Kerf</source>
        <translation>Schnittfuge</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="52"/>
        <source>Force</source>
        <translation>Erzwingen</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="53"/>
        <source>Thickness</source>
        <translation>Blechdicke</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="54"/>
        <source>K factor</source>
        <translation>K-Faktor</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="55"/>
        <source>Side</source>
        <translation>Seite</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="56"/>
        <source>Outline mode</source>
        <translation>Konturmodus</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="57"/>
        <source>Outline tolerance</source>
        <translation>Konturtoleranz</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="82"/>
        <source>(0 = auto)</source>
        <translation>(0 = automatisch)</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="170"/>
        <source>Edit blank</source>
        <translation>Zuschnitt bearbeiten</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="182"/>
        <source>Preview</source>
        <translation>Vorschau</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="255"/>
        <source>Press Preview to compute the blank.</source>
        <translation>Vorschau drücken, um den Zuschnitt zu berechnen.</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="260"/>
        <source>{elements} elements, {iterations} iterations ({reason})</source>
        <translation>{elements} Elemente, {iterations} Iterationen ({reason})</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="262"/>
        <source>blank {width:.2f} x {height:.2f} mm, area {area:.2f} mm^2 (surface {surface:.2f})</source>
        <translation>Zuschnitt {width:.2f} x {height:.2f} mm, Fläche {area:.2f} mm^2 (Oberfläche {surface:.2f})</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="265"/>
        <source>area distortion {area}, angle distortion {angle}, max area strain {strain}, flipped {flipped}</source>
        <translation>Flächenverzerrung {area}, Winkelverzerrung {angle}, max. Flächendehnung {strain}, umgeklappt {flipped}</translation>
    </message>
    <message>
        <location filename="taskpanel.py" line="246"/>
        <source>Error</source>
        <translation>Fehler</translation>
    </message>
</context>
<context>
    <name>RREO_ExportDXF</name>
    <message>
        <location filename="commands.py" line="83"/>
        <source>Export blank to DXF</source>
        <translation>Zuschnitt als DXF exportieren</translation>
    </message>
    <message>
        <location filename="commands.py" line="89"/>
        <source>Write the selected blank(s) to one DXF file: millimetres, closed polylines on CUT_OUTER / CUT_INNER; several blanks side by side, each labelled on layer MARK. Needs ezdxf.</source>
        <translation>Die ausgewählten Zuschnitte in eine DXF-Datei schreiben: Millimeter, geschlossene Polylinien auf CUT_OUTER / CUT_INNER; mehrere Zuschnitte nebeneinander, jeder auf dem Layer MARK beschriftet. Benötigt ezdxf.</translation>
    </message>
</context>
<context>
    <name>RREO_Flatten</name>
    <message>
        <location filename="commands.py" line="52"/>
        <source>Flatten faces</source>
        <translation>Flächen abwickeln</translation>
    </message>
    <message>
        <location filename="commands.py" line="59"/>
        <source>Develop the selected faces into a parametric flat blank with its Sketch.
Select one or more faces (Ctrl+click, several objects are fine), then set the mesh and solver parameters in the task panel.</source>
        <translation>Die ausgewählten Flächen zu einem parametrischen flachen Zuschnitt mit seiner Skizze abwickeln.
Eine oder mehrere Flächen auswählen (Strg+Klick, auch aus mehreren Objekten), dann die Netz- und Löserparameter in der Aufgabenansicht einstellen.</translation>
    </message>
</context>
<context>
    <name>RREO_MapSketchBack</name>
    <message>
        <location filename="commands.py" line="129"/>
        <source>Map sketch back to 3D</source>
        <translation>Skizze auf 3D zurückübertragen</translation>
    </message>
    <message>
        <location filename="commands.py" line="135"/>
        <source>Map a sketch drawn on a flat blank back onto its 3D faces (trim lines designed in the flat).
Select one flat blank and one sketch.</source>
        <translation>Eine auf einem flachen Zuschnitt gezeichnete Skizze auf seine 3D-Flächen zurückübertragen (in der Abwicklung entworfene Beschnittlinien).
Einen flachen Zuschnitt und eine Skizze auswählen.</translation>
    </message>
</context>
<context>
    <name>Workbench</name>
    <message>
        <location filename="InitGui.py" line="19"/>
        <source>RREO Blanks</source>
        <translation>RREO Zuschnitte</translation>
    </message>
    <message>
        <location filename="InitGui.py" line="23"/>
        <source>Flatten selected faces into a parametric sheet-metal blank (RR/EO solver), Sketch and DXF</source>
        <translation>Ausgewählte Flächen zu einem parametrischen Blechzuschnitt abwickeln (RR/EO-Löser), mit Skizze und DXF</translation>
    </message>
    <message>
        <location filename="commands.py" line="18"/>
        <source>&amp;RREO</source>
        <translation>&amp;RREO</translation>
    </message>
    <message>
        <location filename="commands.py" line="21"/>
        <source>RREO</source>
        <translation>RREO</translation>
    </message>
</context>
</TS>

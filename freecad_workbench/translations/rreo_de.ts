<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE TS>
<TS version="2.1" language="de_DE">
<context>
    <name>RREO</name>
    <message>
        <source>Flatten faces</source>
        <translation>Flächen abwickeln</translation>
    </message>
    <message>
        <source>select one or more faces first</source>
        <translation>zuerst eine oder mehrere Flächen auswählen</translation>
    </message>
    <message>
        <source>Export blank to DXF</source>
        <translation>Zuschnitt als DXF exportieren</translation>
    </message>
    <message>
        <source>DXF drawing (*.dxf)</source>
        <translation>DXF-Zeichnung (*.dxf)</translation>
    </message>
    <message>
        <source>RREO: wrote {path}: {outer} outer and {inner} inner loops, area {area:.2f} mm^2</source>
        <translation>RREO: {path} geschrieben: {outer} äußere und {inner} innere Konturen, Fläche {area:.2f} mm^2</translation>
    </message>
    <message>
        <source>Map sketch back to 3D</source>
        <translation>Skizze auf 3D zurückübertragen</translation>
    </message>
    <message>
        <source>select one flat blank and one sketch drawn on it</source>
        <translation>einen flachen Zuschnitt und eine darauf gezeichnete Skizze auswählen</translation>
    </message>
    <message>
        <source>RREO: mapped {sketch} onto the 3D faces as {feat}</source>
        <translation>RREO: {sketch} als {feat} auf die 3D-Flächen übertragen</translation>
    </message>
    <message>
        <source>Theta</source>
        <translation>Theta</translation>
    </message>
    <message>
        <source>Poisson ratio</source>
        <translation>Poissonzahl</translation>
    </message>
    <message>
        <source>Tolerance</source>
        <translation>Toleranz</translation>
    </message>
    <message>
        <source>Max iterations</source>
        <translation>Max. Iterationen</translation>
    </message>
    <message>
        <source>Initial map</source>
        <translation>Startabbildung</translation>
    </message>
    <message>
        <source>Solver mode</source>
        <translation>Lösermodus</translation>
    </message>
    <message>
        <source>Element type</source>
        <translation>Elementtyp</translation>
    </message>
    <message>
        <source>Element size</source>
        <translation>Elementgröße</translation>
    </message>
    <message>
        <source>Deflection</source>
        <translation>Sehnenabweichung</translation>
    </message>
    <message>
        <source>Seams</source>
        <translation>Nähte</translation>
    </message>
    <message>
        <source>Max elements</source>
        <translation>Max. Elemente</translation>
    </message>
    <message>
        <source>Max strain</source>
        <translation>Max. Dehnung</translation>
    </message>
    <message>
        <source>Kerf</source>
        <translation>Schnittfuge</translation>
    </message>
    <message>
        <source>Force</source>
        <translation>Erzwingen</translation>
    </message>
    <message>
        <source>Thickness</source>
        <translation>Blechdicke</translation>
    </message>
    <message>
        <source>K factor</source>
        <translation>K-Faktor</translation>
    </message>
    <message>
        <source>Side</source>
        <translation>Seite</translation>
    </message>
    <message>
        <source>Outline mode</source>
        <translation>Konturmodus</translation>
    </message>
    <message>
        <source>Outline tolerance</source>
        <translation>Konturtoleranz</translation>
    </message>
    <message>
        <source>(0 = auto)</source>
        <translation>(0 = auto)</translation>
    </message>
    <message>
        <source>Edit blank</source>
        <translation>Zuschnitt bearbeiten</translation>
    </message>
    <message>
        <source>Preview</source>
        <translation>Vorschau</translation>
    </message>
    <message>
        <source>Press Preview to compute the blank.</source>
        <translation>Vorschau drücken, um den Zuschnitt zu berechnen.</translation>
    </message>
    <message>
        <source>{elements} elements, {iterations} iterations ({reason})</source>
        <translation>{elements} Elemente, {iterations} Iterationen ({reason})</translation>
    </message>
    <message>
        <source>blank {width:.2f} x {height:.2f} mm, area {area:.2f} mm^2 (surface {surface:.2f})</source>
        <translation>Zuschnitt {width:.2f} x {height:.2f} mm, Fläche {area:.2f} mm^2 (Oberfläche {surface:.2f})</translation>
    </message>
    <message>
        <source>area distortion {area}, angle distortion {angle}, max area strain {strain}, flipped {flipped}</source>
        <translation>Flächenverzerrung {area}, Winkelverzerrung {angle}, max. Flächendehnung {strain}, umgeklappt {flipped}</translation>
    </message>
    <message>
        <source>Error</source>
        <translation>Fehler</translation>
    </message>
    <message>
        <source>No blank: the error is shown at the top.</source>
        <translation>Kein Zuschnitt: der Fehler steht oben.</translation>
    </message>
    <message>
        <source>(0 = off)</source>
        <translation>(0 = aus)</translation>
    </message>
    <message>
        <source>Area strain</source>
        <translation>Flächendehnung</translation>
    </message>
    <message>
        <source>Max cuts</source>
        <translation>Max. Schnitte</translation>
    </message>
    <message>
        <source>Cut time limit</source>
        <translation>Zeitlimit der Schnitte</translation>
    </message>
    <message>
        <source>Strain radius</source>
        <translation>Dehnungsradius</translation>
    </message>
    <message>
        <source>Seam edges</source>
        <translation>Nahtkanten</translation>
    </message>
    <message>
        <source>Use selected edges</source>
        <translation>Ausgewählte Kanten verwenden</translation>
    </message>
    <message>
        <source>Select edges of the part in the 3D view (Ctrl+click for several), then press this: the blank is cut open along them</source>
        <translation>Kanten des Teils in der 3D-Ansicht auswählen (Strg+Klick für mehrere), dann hier klicken: der Zuschnitt wird an ihnen aufgeschnitten</translation>
    </message>
    <message>
        <source>Clear</source>
        <translation>Leeren</translation>
    </message>
    <message>
        <source>none (the Seams rule)</source>
        <translation>keine (die Regel von Seams)</translation>
    </message>
    <message>
        <source>Select one or more edges of the part in the 3D view first.</source>
        <translation>Zuerst eine oder mehrere Kanten des Teils in der 3D-Ansicht auswählen.</translation>
    </message>
    <message>
        <source>Element stiffness</source>
        <translation>Elementsteifigkeit</translation>
    </message>
</context>
<context>
    <name>RREO_ExportDXF</name>
    <message>
        <source>Export blank to DXF</source>
        <translation>Zuschnitt als DXF exportieren</translation>
    </message>
    <message>
        <source>Write the selected blank(s) to one DXF file: millimetres, closed polylines on CUT_OUTER / CUT_INNER; several blanks side by side, each labelled on layer MARK. Needs ezdxf.</source>
        <translation>Die ausgewählten Zuschnitte in eine DXF-Datei schreiben: Millimeter, geschlossene Polylinien auf CUT_OUTER / CUT_INNER; mehrere Zuschnitte nebeneinander, jeder auf dem Layer MARK beschriftet. Benötigt ezdxf.</translation>
    </message>
</context>
<context>
    <name>RREO_Flatten</name>
    <message>
        <source>Flatten faces</source>
        <translation>Flächen abwickeln</translation>
    </message>
    <message>
        <source>Develop the selected faces into a parametric flat blank with its Sketch.
Select one or more faces (Ctrl+click, several objects are fine), then set the mesh and solver parameters in the task panel. Edges selected with the faces are the seams the blank is cut open along.</source>
        <translation>Die ausgewählten Flächen zu einem parametrischen flachen Zuschnitt mit seiner Skizze abwickeln.
Eine oder mehrere Flächen auswählen (Strg+Klick, auch aus mehreren Objekten), dann die Netz- und Löserparameter in der Aufgabenansicht einstellen. Mit den Flächen ausgewählte Kanten sind die Nähte, an denen der Zuschnitt aufgeschnitten wird.</translation>
    </message>
</context>
<context>
    <name>RREO_MapSketchBack</name>
    <message>
        <source>Map sketch back to 3D</source>
        <translation>Skizze auf 3D zurückübertragen</translation>
    </message>
    <message>
        <source>Map a sketch drawn on a flat blank back onto its 3D faces (trim lines designed in the flat).
Select one flat blank and one sketch.</source>
        <translation>Eine auf einem flachen Zuschnitt gezeichnete Skizze auf seine 3D-Flächen zurückübertragen (in der Abwicklung entworfene Beschnittlinien).
Einen flachen Zuschnitt und eine Skizze auswählen.</translation>
    </message>
</context>
<context>
    <name>Workbench</name>
    <message>
        <source>RREO Blanks</source>
        <translation>RREO Zuschnitte</translation>
    </message>
    <message>
        <source>Flatten selected faces into a parametric sheet-metal blank (RR/EO solver), Sketch and DXF</source>
        <translation>Ausgewählte Flächen zu einem parametrischen Blechzuschnitt abwickeln (RR/EO-Löser), mit Skizze und DXF</translation>
    </message>
    <message>
        <source>&amp;RREO</source>
        <translation>&amp;RREO</translation>
    </message>
    <message>
        <source>RREO</source>
        <translation>RREO</translation>
    </message>
</context>
</TS>

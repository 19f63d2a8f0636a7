<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>RREO Blanks</name>
  <description>Sheet-metal blank development: flatten selected faces (developable or doubly curved) into a parametric flat blank with Sketch and DXF output, using the RR/EO solver (rigid registration and energy optimisation).</description>
  <version>0.1.0</version>
  <date>2026-12-13</date>
  <maintainer email="rreo@example.org">rreo developers</maintainer>
  <license file="LICENSE">LGPL-2.1-or-later</license>
  <url type="repository" branch="main">https://github.com/rreo/rreo</url>
  <url type="bugtracker">https://github.com/rreo/rreo/issues</url>
  <icon>freecad_workbench/icons/rreo_workbench.svg</icon>
  <content>
    <workbench>
      <name>RREO Blanks</name>
      <classname>RreoWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>freecad_workbench/icons/rreo_workbench.svg</icon>
      <freecadmin>0.20.0</freecadmin>
      <pythonmin>3.8</pythonmin>
      <tag>sheet metal</tag>
      <tag>unfold</tag>
      <tag>flatten</tag>
      <tag>DXF</tag>
      <depend type="python">numpy</depend>
      <depend type="python">scipy</depend>
      <depend type="python">ezdxf</depend>
    </workbench>
  </content>
</package>

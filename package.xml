<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>RREO Blanks</name>
  <description>Sheet-metal blank development: flatten selected faces (developable or doubly curved) into a parametric flat blank with Sketch and DXF output, using the RR/EO solver (rigid registration and energy optimisation). Needs scipy (shipped with FreeCAD) and, for DXF export, ezdxf installed with --no-deps (see README).</description>
  <version>0.1.0</version>
  <date>2026-12-17</date>
  <maintainer>rreo developers</maintainer>
  <author>rreo developers</author>
  <license file="LICENSE">LGPL-2.1-or-later</license>
  <url type="repository" branch="main">https://github.com/rreo/rreo</url>
  <url type="bugtracker">https://github.com/rreo/rreo/issues</url>
  <url type="readme">https://github.com/rreo/rreo/blob/main/README.md</url>
  <icon>freecad_workbench/icons/rreo_workbench.svg</icon>
  <content>
    <workbench>
      <name>RREO Blanks</name>
      <classname>RreoWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>freecad_workbench/icons/rreo_workbench.svg</icon>
      <freecadmin>0.20.0</freecadmin>
      <pythonmin>3.10</pythonmin>
      <tag>sheet metal</tag>
      <tag>unfold</tag>
      <tag>flatten</tag>
      <tag>DXF</tag>
      <depend type="internal">Part</depend>
      <depend type="internal">Sketcher</depend>
      <!-- numpy ships with every FreeCAD, so the Addon Manager never installs it. scipy and ezdxf are
           left out on purpose: an automatic pip install would bring its own numpy beside FreeCAD's
           (the README installs ezdxf into AdditionalPythonPackages with pip's no-deps option). -->
      <depend type="python">numpy</depend>
    </workbench>
  </content>
</package>

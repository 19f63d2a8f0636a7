"""File formats: mesh readers and writers, DXF, the report picture, atomic output."""

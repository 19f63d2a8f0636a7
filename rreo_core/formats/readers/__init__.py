"""Format readers behind :func:`rreo_core.formats.meshfiles.read_mesh` (pure numpy / scipy)."""

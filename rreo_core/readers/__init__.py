"""Format readers behind :func:`rreo_core.meshfiles.read_mesh` (pure numpy / scipy)."""

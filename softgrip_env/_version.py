"""The package version, in a module of its own: hatch reads it from here, and every module that
writes provenance imports it from here (not from the package root, which registers the tasks)."""

__version__ = "0.1.0"

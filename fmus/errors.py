"""The builders' error, in a module of its own: the command line catches it on every command, and importing
:mod:`fmus.build` (pythonfmu, the adapter) for that alone would be a good part of a short command's start-up."""


class BuildError(RuntimeError):
    """An FMU could not be built."""

"""auv_cosim: the application on top of the co-simulation engine (:mod:`orchestrator`) and the physics
core (:mod:`auv_core`): the ``auv-cosim`` command line, the paper's comparison matrix, metrics, figures,
the system files, sweep analyses, the verification and the reproduction report.

Layers (README.md, Layout): ``auv_core`` and ``orchestrator`` import nothing of this package;
``fmus`` imports only ``auv_core``.
"""

__all__ = ["__version__"]


def __getattr__(name: str) -> str:
    """``__version__``, the engine's (looked up lazily, :mod:`orchestrator`)."""
    if name != "__version__":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import orchestrator

    return orchestrator.__version__

"""auv_cosim: the application on top of the co-simulation engine (:mod:`orchestrator`) and the physics
core (:mod:`auv_core`): the ``auv-cosim`` command line, the paper's comparison matrix, metrics, figures,
the system files, sweep analyses, the verification and the reproduction report.

Layers (README.md, Layout): ``auv_core`` and ``orchestrator`` import nothing of this package;
``fmus`` imports only ``auv_core``.
"""

from orchestrator import __version__

__all__ = ["__version__"]

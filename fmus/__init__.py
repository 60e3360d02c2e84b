"""Sources of the auv-cosim FMUs (one folder per block of the paper's Simulink diagram) and their builder.

Each ``<block>/<name>_fmu.py`` is a pythonfmu slave script; ``auvfmu.py`` is the adapter base class every
FMU bundles; ``build.py`` packs them into ``build/fmus/*.fmu``.
"""

"""auv_core: the physics and control core of auv-cosim, free of FMI.

Kinematics (paper Eqs. 1-6), dynamics (Eq. 10), reaction torque (Eqs. 7-8), disturbances and reference
trajectories (Section 4) as plain functions and small classes over floats. Every FMU of the project is a
thin adapter over this package, which each FMU bundles whole (with its ``data/`` files).
"""

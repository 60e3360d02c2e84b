"""What the paper reports, as data (Ju et al. 2024, Section 4.4 and the Conclusions; docs/MODEL.md section 9).

These are the numbers and statements of the paper we compare our runs with; nothing here is ours. The
convergence time is defined as in docs/MODEL.md section 9: the first time after which |e| stays inside a band
(0.1 m in position, 0.02 rad in attitude) to the end of the run.
"""

from __future__ import annotations

CITATION = (
    "Ju, Cai, Liu, Zhang, Dual-Loop Integral Sliding Mode Control-Based Path Tracking with Reaction Torque "
    "for Autonomous Underwater Vehicle, J. Mar. Sci. Eng. 2024, 12(3), 404"
)

CONVERGENCE_IMPROVEMENT = {
    # (scene, axis, baseline): how much faster (%) DLISMC converges than the baseline, Section 4.4.
    # Scene 1: "in the x and y directions, the proposed DLISMC is 16% and 23% faster than the DLPID algorithm,
    # and 70% and 72% faster than the PID algorithm"; "in the z direction, the DLISMC is 0.1% faster than the
    # PID and ... 74% faster than the DLPID".
    (1, "x", "DLPID"): 16.0,
    (1, "y", "DLPID"): 23.0,
    (1, "z", "DLPID"): 74.0,
    (1, "x", "PID"): 70.0,
    (1, "y", "PID"): 72.0,
    (1, "z", "PID"): 0.1,
    # Scene 2: "the DLISMC converges 35%, 68%, and 62% faster than the DLPID and 50%, 60%, and 27% in the
    # x, y, and z directions, respectively" (the second triple: than the PID).
    (2, "x", "DLPID"): 35.0,
    (2, "y", "DLPID"): 68.0,
    (2, "z", "DLPID"): 62.0,
    (2, "x", "PID"): 50.0,
    (2, "y", "PID"): 60.0,
    (2, "z", "PID"): 27.0,
}

CONVERGENCE_BANDS = {"x": 0.1, "y": 0.1, "z": 0.1, "phi": 0.02, "theta": 0.02, "psi": 0.02}
"""docs/MODEL.md section 9: the band |e| must stay inside (m, rad)."""

THRUST_LIMIT = 200.0
"""Section 4.1: the saturation limit of each of the six thrust channels (N, N m)."""

STATEMENTS = {
    "thrust": (
        "the thrusts during tracking are all within the +/-200 N limit, and the curve of the thrusts changes "
        "smoothly (Section 4.4, Scene 2, Figure 19)"
    ),
    "roll": (
        "under the influence of reaction torque, the DLPID algorithm is unstable in the roll angle and roll "
        "speed, and cannot stabilize the attitude of the AUV; the DLISMC controller can stably control the AUV "
        "even with reaction torque disturbances (Section 4.4)"
    ),
    "compensation": (
        "a reaction torque model is introduced to statically compensate the attitude control of the AUV, so as "
        "to effectively improve the stability of the AUV's attitude (Conclusions)"
    ),
    "robustness": (
        "the DLISMC has a smaller tracking error, faster convergence speed, and more robustness against external "
        "disturbances and reaction torque (Abstract); it is robust to model uncertainties (Section 1)"
    ),
}

"""verification: an independent check of the co-simulation and the generator of the reproduction report.

``monolithic``
    The paper's closed loop (plant, disturbance, reference, controller with a zero-order hold at the
    communication step) in one process, without FMI, integrated between samples by
    ``scipy.integrate.solve_ivp`` instead of the plant's RK4. The equations are ``auv_core``'s (one source
    of truth); the independence is in the integration and the orchestration.
``agreement``
    The co-simulation (through the orchestrator and the SSP systems) against that reference: differences,
    the RK4 order check, and the sensitivity of the relay-like DLISMC ``paper`` preset.
``paper_claims``
    What the paper reports (docs/MODEL.md section 9), as data.
``claims``, ``ablation``, ``report``
    The reproduction report: run the comparison matrix and the ablation, evaluate the paper's claims
    against the run, write ``claims.json`` and render ``docs/REPRODUCTION.md`` from it.
"""

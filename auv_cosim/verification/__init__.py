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
``ablation``, ``noise``
    The ablation (reaction torque and its compensation, +-20 % model error, eps) and the noise floor (the
    comparison matrix rerun with its initial state perturbed by 1e-9).
``runs``, ``claims``, ``render``, ``report``
    The reproduction report in three steps: running everything (``runs``), evaluating the paper's claims
    over the grid of convergence definitions and against the noise floor (``claims``), rendering
    ``REPRODUCTION.md`` from ``claims.json`` with the prose in ``templates/REPRODUCTION.md``
    (``render``); ``report`` is the command that puts them together, ``figures`` draws its figures.
"""

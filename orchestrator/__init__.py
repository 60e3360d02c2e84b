"""orchestrator: the auv-cosim co-simulation master on fmpy's FMI 2.0 API, and its command line."""

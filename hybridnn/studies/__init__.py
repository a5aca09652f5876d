"""Studies built on scenarios: the paper reproduction, the controller comparison, sweeps.

Depends on the scenario layer and below, and on `hybridnn.reports` for figures.
"""

"""The simulation layer: plants, faults, the closed loop, trajectories and their metrics.

Depends on `hybridnn.model` and `hybridnn.control`.
"""

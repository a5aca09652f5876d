"""The simulation layer: plants, faults, the closed loop, trajectories and their metrics.

Depends on :mod:`hybridnn.model` and :mod:`hybridnn.control`.
"""

"""The control layer: the controller interface, the hybrid controller, its parts, baselines.

Depends on `hybridnn.model` only.
"""

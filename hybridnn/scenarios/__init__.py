"""The scenario layer: scenario files, their schema, and the paper's cases.

Depends on the model, control and simulation layers.
"""

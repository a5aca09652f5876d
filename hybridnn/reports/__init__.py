"""Reports: figures and the meshcat viewer. Depends on the model and simulation layers only."""

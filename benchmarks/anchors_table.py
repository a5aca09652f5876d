"""The anchor laws beside hybridnn and the two textbook baselines on the panda's table.

Writes ``out/anchors/compare.md`` (the table of docs/anchors.md), ``compare.json`` and
``compare.png``: 4 s of ``examples/panda_table_circle.toml`` without the force bound, so
that each whole run is compared. The anchors' names are registered here where the
library's registry does not list them yet.
"""

from __future__ import annotations

from hybridnn.scenarios import baselines
from hybridnn.scenarios.build import load_scenario
from hybridnn.scenarios.registry import CONTROLLERS
from hybridnn.studies.compare import compare

ANCHORS = ("admittance", "fzi-force", "fzi-compliance", "franka-force", "osc")
NAMES = ("hybridnn", "raibert-craig", "impedance", *ANCHORS)

if __name__ == "__main__":
    for name in ANCHORS:
        if name not in CONTROLLERS:
            CONTROLLERS.register(name, getattr(baselines, name.replace("-", "_")))
    scenario = load_scenario("examples/panda_table_circle.toml", ["simulation.max_force='none'"])
    compare(scenario, NAMES, "out/anchors")
    print(open("out/anchors/compare.md").read())

"""The anchor laws beside hybridnn and the two textbook baselines on the panda's table.

Writes ``out/anchors/compare.md`` (the table of docs/anchors.md), ``compare.json`` and
``compare.png``: 4 s of ``examples/panda_table_circle.toml`` without the force bound, so
that each whole run is compared.
"""

from __future__ import annotations

from hybridnn.scenarios.build import load_scenario
from hybridnn.scenarios.registry import CONTROLLERS
from hybridnn.studies.compare import compare

#: Every controller the library registers: hybridnn, the two baselines and the anchors.
NAMES = CONTROLLERS.library

if __name__ == "__main__":
    scenario = load_scenario("examples/panda_table_circle.toml", ["simulation.max_force='none'"])
    compare(scenario, NAMES, "out/anchors")
    print(open("out/anchors/compare.md").read())

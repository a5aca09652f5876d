site_name: hybridnn
site_description: Neural-network hybrid force/position control for any URDF arm (Kumar et al., IJPEM 2011)
repo_name: hybridnn
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  features:
    - content.code.copy
nav:
  - Home: index.md
  - Paper reproduction: reproduction.md
  - Any arm: any-arm.md
  - Defaults and the stability check: defaults.md
  - Friction, the 6-axis sensor and MuJoCo: plants.md
  - Several force directions: force-directions.md
  - Curved and unknown surfaces: curved-surfaces.md
  - Scenario keys: scenario-keys.md
  - Every feature with every other: combinations.md
  - Faults, robust learning and sweeps: faults-and-sweeps.md
  - Side by side with the classic controllers: comparison.md
  - The anchors, ported: anchors.md
  - The board, every controller on every cell: board.md
  - The viewer: viewer.md
  - Benchmarks: benchmarks.md
  - Design: design.md
  - API reference: api.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: google
            show_source: false
            members_order: source
            show_root_heading: true
            show_if_no_docstring: true
            scoped_crossrefs: true
            heading_level: 2
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true

site_name: mrvalve
site_description: Magnetics of magneto-rheological valves, from the config to the quarter car
docs_dir: docs
site_dir: site
strict: true
hooks:
  - mkdocs_hooks.py  # doctest examples in docstrings render as code
theme:
  name: mkdocs
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
  - admonition
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_submodules: true
            show_root_heading: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2
nav:
  - Overview: index.md
  - Guide:
      - Configs: guide/configs.md
      - Solve (fe, fd): guide/solve.md
      - Lookup tables: guide/tables.md
      - Evaluate: guide/evaluate.md
      - Sweeps and the optimiser: guide/sweeps.md
      - Transient (eddy currents): guide/transient.md
      - FEMM backend: guide/femm.md
      - Strut and quarter car: guide/strut.md
      - Reconciliation: guide/reconcile.md
  - Validation:
      - Solvers: validation/solver.md
      - How close to the thesis: validation/thesis.md
      - Transient solver: validation/transient.md
      - Strut and ride: validation/ride.md
      - Reconciliation campaigns: validation/reconcile.md
      - Thesis numbers: thesis_numbers.md
      - MR4S4 off-state: mr4s4_offstate.md
      - Data sources: data_sources.md
  - Performance:
      - Solver: performance/solver.md
      - Design loop: performance/design_loop.md
      - Transient: performance/transient.md
      - Strut and ride: performance/system.md
      - Example commands: performance/examples.md
  - Reference:
      - top-level modules: reference/core.md
      - magnetics: reference/magnetics.md
      - geometry: reference/geometry.md
      - tables: reference/tables.md
      - evaluation: reference/evaluation.md
      - hydraulics: reference/hydraulics.md
      - studies: reference/studies.md
      - system: reference/system.md
      - reconcile: reference/reconcile.md
      - io: reference/io.md
      - plots: reference/plots.md
  - Layout: layout.md
  - Dependencies: dependencies.md

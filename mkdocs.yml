site_name: aik_pin
site_description: URDF-driven inverse kinematics on Pinocchio that stays accurate under a wrong model
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false  # site/index.html and every page open from the file system
exclude_docs: |
  tools/
watch:  # mkdocs serve rebuilds on changes to the docstrings and the included files too
  - aik_pin
  - examples

theme:
  name: material
  font: false  # the system fonts: the site loads nothing from the network
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    primary: indigo

extra_css:
  - stylesheets/extra.css

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [!relative $config_dir]  # the repository root, from any working folder
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            extensions:
              - docs/tools/griffe_sphinx.py:SphinxRoles
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            show_symbol_type_heading: true
            filters: ["!^_"]

nav:
  - Getting started: index.md
  - Concepts: DESIGN.md
  - Features:
      - Laws and gains: guide/laws.md
      - pink and mink as laws: guide/peers.md
      - Tasks and trajectories: guide/tasks.md
      - Your own motions: guide/motions.md
      - Several tasks: guide/multitask.md
      - Joint limits: guide/joint-limits.md
      - Collision avoidance: guide/collision.md
      - Plants: guide/plants.md
      - Uncertainty: guide/uncertainty.md
      - The online loop: guide/tracker.md
      - Experiment files: guide/experiment-files.md
      - Monte Carlo sweeps: guide/sweeps.md
      - Viewer: guide/viewer.md
      - Live: guide/live.md
  - Gallery: gallery.md
  - Reports:
      - Reproduction: REPRODUCTION.md
      - Performance: PERFORMANCE.md
      - Reliability: RELIABILITY.md
      - Viewer screenshots: VIEWER.md
  - API reference:
      - api/index.md
      - api/model.md
      - api/trajectories.md
      - api/controllers.md
      - api/uncertainty.md
      - api/sim.md
      - api/plants.md
      - api/collision.md
      - api/experiment.md
      - api/sweep.md
      - api/viewer.md
      - api/errors.md

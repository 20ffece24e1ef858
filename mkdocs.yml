# The documentation site: `pip install -e '.[docs]' && mkdocs build --strict`
# (what .ci/run does); `mkdocs serve` to read it while writing. strict turns
# every warning into a failure: a broken link, anchor or API reference, and a
# page left out of the nav below.
site_name: swarmphys
site_description: A physics-based 2D simulator of behavior-based robot swarms, on pymunk
docs_dir: docs
site_dir: site
strict: true
theme:
  name: mkdocs
  navigation_depth: 3

nav:
  - Home: index.md
  - User guide:
      - Getting started: guide/getting-started.md
      - Watching and recording: guide/viewer.md
      - Sweeps, results, plots: guide/sweep.md
      - Reproducing the paper: guide/reproduction.md
      - Robustness: guide/robustness.md
      - Learning controllers: guide/learning.md
      - "Extending: sensors and drives": guide/extending.md
  - Reference:
      - Scenario format: reference/scenario-format.md
      - Command line: reference/command-line.md
      - Report and output files: reference/report.md
      - Python API: reference/api.md
      - Code layout: reference/layout.md
      - The model as implemented: reference/model.md
      - Tests: reference/testing.md
  - Notes:
      - Performance: notes/performance.md
      - Where the sweep's steps go: notes/sweep-length.md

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
            extensions: [scripts/griffe_roles.py:SphinxRoles]
            docstring_style: google
            docstring_section_style: table
            merge_init_into_class: true
            members_order: source
            filters: ["!^_"]
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            show_symbol_type_heading: true
            heading_level: 2

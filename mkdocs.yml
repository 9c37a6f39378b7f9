# The lavahazard documentation site: `mkdocs build --strict` (tests/test_docs.py does it).
#
# docs/hooks.py generates what must not drift from the code: the scenario reference (from
# lavahazard.scenario.schema_markdown), the CLI reference (from the click group), the API
# page's list of modules, and the gallery pictures, simulated and rendered during the build.
# It also leaves out of the nav the pages that are not written yet, and executes the notebooks
# of notebooks/ into the site (rendered with their outputs by mkdocs-jupyter).
site_name: lavahazard
site_description: >-
  Lava-flow hazard assessment in Python: a Numba SPH shallow-layer solver on Landlab terrain,
  with CF NetCDF hazard maps and pyvista pictures.
copyright: lavahazard developers, BSD 3-Clause licence

docs_dir: docs
exclude_docs: |
  *.py
  __pycache__/

hooks:
  - docs/hooks.py

theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections
    - navigation.top
    - navigation.footer
    - search.highlight
    - toc.follow
  palette:
    - scheme: default
      primary: deep orange
      accent: amber

plugins:
  - search
  # renders the notebooks that docs/hooks.py executed (so not executed again here), with a
  # download of the executed copy beside each page
  - mkdocs-jupyter:
      include: ["*.ipynb"]
      execute: false
      include_source: true
      cache: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            docstring_section_style: list
            merge_init_into_class: true
            members_order: source
            filters: ["!^_"]
            heading_level: 3
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            show_if_no_docstring: false
            summary: true

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.superfences

# Pages that do not exist when the site is built are left out of this nav by docs/hooks.py
# (validation, accuracy, performance and ensemble are written separately), so the strict
# build passes with or without them.
nav:
  - Home: index.md
  - Getting started: getting_started.md
  - Scenarios (reference): scenarios.md
  - Physics: physics.md
  - Validation: validation.md
  - Accuracy vs cost: accuracy.md
  - Performance: performance.md
  - Ensembles: ensemble.md
  - CLI: cli.md
  - API: api.md
  - Gallery: gallery.md
  - Architecture: architecture.md
  - Adding a physical effect: adding_an_effect.md

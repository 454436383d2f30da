site_name: jsph
site_description: Differentiable, vectorised weakly-compressible SPH in pure JAX with space-variable smoothing length
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md
  - Getting started: getting_started.md
  - User guide:
      - Output (HDF5): output.md
      - ParaView and pictures: paraview.md
      - Case files: case_files.md
      - Your own scene: custom_scene.md
      - Graded models and variable h: variable_h.md
      - Water entry (rigid bodies): water_entry.md
      - Multiphase (bubbles, surface tension): multiphase.md
      - Neighbour search: nnps.md
      - Gradients, calibration, batches: gradients.md
      - Architecture: architecture.md
      - Reliability: reliability.md
  - Notebooks:
      - Quickstart: notebooks/quickstart.ipynb
      - Own geometry, graded model, variable h: notebooks/graded_variable_h.ipynb
      - Calibrating the smoothing-length ratio: notebooks/calibrate_h_ratio.ipynb
      - Batch sweep, speed vs accuracy: notebooks/batch_sweep.ipynb
  - Validation: validation.md
  - Benchmarks: benchmarks.md
  - API reference:
      - Running: api/running.md
      - Differentiable runs: api/differentiable.md
      - Core types: api/core.md
      - Input / output: api/io.md

# a missing nav page or a broken link fails `mkdocs build --strict` (tests/test_docs.py)
validation:
  nav:
    omitted_files: info
  links:
    not_found: warn
    anchors: warn

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocs-jupyter:
      # the notebooks are committed with their outputs (tests/test_notebooks.py executes them)
      execute: false
      include_source: true
      include: ["*.ipynb"]
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 2

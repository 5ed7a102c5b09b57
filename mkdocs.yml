site_name: slsim
site_description: A physically based simulator of laser-dot structured-light sensors on planetary surfaces
repo_url: ""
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
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
# The notebook pages are the notebooks executed, small, from a fresh scratch
# folder (docs/hooks/notebooks.py); a cell that raises fails the build.
hooks:
  - docs/hooks/notebooks.py
exclude_docs: |
  /hooks/
plugins:
  - search
  - mkdocs-jupyter:
      include: ["notebooks/*.ipynb"]
      execute: true
      allow_errors: false
      # Off: the cache is keyed on the notebook alone, so it would show
      # outputs of older slsim code (and hide its errors).
      cache: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_submodules: true
            show_source: false
            members_order: source
            heading_level: 2
            show_root_heading: false
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Gallery: gallery.md
  - Commands:
      - design: commands/design.md
      - budget: commands/budget.md
      - render: commands/render.md
      - expose: commands/expose.md
      - dataset: commands/dataset.md
      - reexpose: commands/reexpose.md
      - detect: commands/detect.md
      - score: commands/score.md
      - fig13: commands/fig13.md
      - sweep: commands/sweep.md
      - pixl: commands/pixl.md
  - Scene files: scenes.md
  - Spectra and provenance: spectra.md
  - The chain and its rooms: chain.md
  - Field validation: field-validation.md
  - The promise under faults: faults.md
  - GPU: gpu.md
  - Benchmarks: benchmarks.md
  - Library: library.md
  - Development: development.md
  - Notebooks:
      - Quick start: notebooks/quickstart.ipynb
      - Sensor design: notebooks/01_sensor_design.ipynb
      - Day and night renders: notebooks/02_render_day_night.ipynb
      - Virtual bumper: notebooks/03_virtual_bumper.ipynb
      - PIXL: notebooks/04_pixl.ipynb
  - API reference:
      - slsim.physics: api/physics.md
      - slsim.camera: api/camera.md
      - slsim.perception: api/perception.md
      - slsim.scoring: api/scoring.md
      - slsim.design: api/design.md
      - slsim.rig: api/rig.md
      - slsim.spectral: api/spectral.md
      - slsim.config: api/config.md
      - slsim.products: api/products.md
      - slsim.world: api/world.md
      - slsim.render: api/render.md
      - slsim.pipeline: api/pipeline.md
  - References: references.md

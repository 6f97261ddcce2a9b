site_name: synth
site_description: Optimal design of underactuated fingers of 2 or more phalanges (Birglen & Gosselin)
docs_dir: docs
site_dir: site
strict: true
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - How-to guides:
      - A catalogue design: how-to/catalogue.md
      - Tolerances: how-to/tolerances.md
      - A Pareto front: how-to/pareto.md
      - MuJoCo checks: how-to/mujoco.md
      - The studio: how-to/studio.md
      - Fingers of n phalanges: how-to/n-phalanges.md
      - Parts and drawings: how-to/parts.md
      - Printable 3D parts: parts.md
      - From Python: python.md
  - File formats: files.md
  - Theory:
      - Equations and methods: theory.md
      - Conventions and errata: conventions.md
  - CLI reference: cli.md
  - API reference: reference.md
  - Gallery: gallery.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature: true
            show_signature_annotations: true
            separate_signature: true
            line_length: 100
            heading_level: 3
            members_order: source
            show_if_no_docstring: false
            merge_init_into_class: true
            filters: ["!^_"]
exclude_docs: |
  cli_reference.py
  grasp_frame.py
  gallery.py

site_name: synth
site_description: Optimal design of underactuated fingers of 2 or more phalanges (Birglen & Gosselin)
docs_dir: docs
site_dir: site
strict: true
nav:
  - Home: index.md
  - Python API: python.md
  - API reference: reference.md
  - CLI reference: cli.md
  - Fingers of n phalanges: chain.md
  - Printable parts: parts.md
  - Studio: studio.md
  - Conventions: conventions.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            members_order: source
            docstring_style: sphinx
            show_if_no_docstring: false
            merge_init_into_class: true
exclude_docs: |
  cli_reference.py

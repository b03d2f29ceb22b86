site_name: qprr
site_description: >-
  Resolved-rate trajectory generation for manipulators: every Jacobian pseudo-inverse posed as
  the least-squares problem it solves, solved as a QP and cross-checked against its closed form.
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            members_order: source
            heading_level: 3

markdown_extensions:
  - admonition
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences
  - pymdownx.highlight
  - tables
  - toc:
      permalink: true

extra_javascript:
  # MathJax 3 renders the \( \) and \[ \] that arithmatex (generic mode) emits.
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

nav:
  - Home: index.md
  - Theory:
      - Pseudo-inverse variants: theory/variants.md
      - Joint limits: theory/limits.md
  - Guide:
      - From waypoints to MuJoCo: guide/pipeline.md
      - Real robots (Menagerie, URDF): guide/robots.md
      - Resolved rate: guide/resolved_rate.md
      - Drift, singularities and convergence: guide/drift_and_singularities.md
      - Benchmarks and solver comparison: guide/benchmarks.md
      - Extending qprr: guide/extending.md
  - QP backends: solvers.md
  - Errors: errors.md
  - API reference: api.md

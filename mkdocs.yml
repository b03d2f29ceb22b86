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
  - Installation: installation.md
  - From the notes to the code: notes_to_code.md
  - Theory:
      - Pseudo-inverse variants: theory/variants.md
      - Joint limits: theory/limits.md
  - Guide:
      - From waypoints to MuJoCo: guide/pipeline.md
      - Real robots (Menagerie, URDF): guide/robots.md
      - Resolved rate: guide/resolved_rate.md
      - Drift, singularities and convergence: guide/drift_and_singularities.md
      - Adaptive damping: guide/adaptive_damping.md
      - Direction-preserving limits: guide/preserve_direction.md
      - Strict task priority: guide/priority.md
      - Null-space preferences: guide/nullspace.md
      - Acceleration limits: guide/acceleration.md
      - Benchmarks and solver comparison: guide/benchmarks.md
      - Extending qprr: guide/extending.md
  - QP backends: solvers.md
  - Errors: errors.md
  - Gallery: gallery.md
  - API reference:
      - api/index.md
      - qprr.robot: api/robot.md
      - qprr.model_info: api/model_info.md
      - qprr.lie: api/lie.md
      - qprr.poses: api/poses.md
      - qprr.variants: api/variants.md
      - qprr.limits: api/limits.md
      - qprr.constraints: api/constraints.md
      - qprr.backends: api/backends.md
      - qprr.fastpath: api/fastpath.md
      - qprr.kernel: api/kernel.md
      - qprr.residual: api/residual.md
      - qprr.direction: api/direction.md
      - qprr.cross_check: api/cross_check.md
      - qprr.deferred: api/deferred.md
      - qprr.solution: api/solution.md
      - qprr.solve: api/solve.md
      - qprr.stepper: api/stepper.md
      - qprr.secondary: api/secondary.md
      - qprr.paths: api/paths.md
      - qprr.timing: api/timing.md
      - qprr.waypoints: api/waypoints.md
      - qprr.reference: api/reference.md
      - qprr.resolved_rate: api/resolved_rate.md
      - qprr.priority: api/priority.md
      - qprr.ik: api/ik.md
      - qprr.initial: api/initial.md
      - qprr.trajectory: api/trajectory.md
      - qprr.track: api/track.md
      - qprr.actuation: api/actuation.md
      - qprr.tracklog: api/tracklog.md
      - qprr.plot: api/plot.md
      - qprr.render: api/render.md
      - qprr.records: api/records.md
      - qprr.reprs: api/reprs.md
      - qprr.cli: api/cli.md
      - qprr.demo: api/demo.md
      - qprr.compare: api/compare.md
      - qprr.errors: api/errors.md
      - qprr.validation: api/validation.md
      - qprr.extras: api/extras.md
      - qprr.outputs: api/outputs.md
      - qprr.resources: api/resources.md

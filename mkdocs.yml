# The API reference site: the narrative pages of docs/ and a reference built from the docstrings
# (mkdocstrings). Build it with `.venv/bin/mkdocs build --strict` (into site/, git-ignored) or
# browse it with `.venv/bin/mkdocs serve`; docs/api.md says more, tests/test_docs_site.py builds
# it strictly in the suite. The `docs` extra (in `dev`) installs what it needs.
site_name: lc-planner
site_description: Personalized lane-change trajectory planning, and the Gymnasium environment LaneChange-v0
docs_dir: docs
site_dir: site
# Pages as files (reference/lc_env.env.html), so that site/ can be browsed from the disk too.
use_directory_urls: false
strict: true
# The site's own machinery (hooks, griffe extensions) is not a page.
exclude_docs: |
  /_mkdocs/
# `mkdocs serve` rebuilds when these change too (the docstrings, the home page).
watch:
  - README.md
  - lc_env
  - planner
hooks:
  - docs/_mkdocs/hooks.py  # the README as the home page, and the pages' links to it

theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections
    - navigation.top
    - search.highlight
    - toc.follow

validation:
  links:
    # The pages link into the repository beyond docs/ (benchmarks/, source files, the README's
    # directory links), which GitHub shows and the site cannot hold: reported, not failed.
    # tests/test_docs.py checks that every relative link of these pages exists.
    not_found: info
    unrecognized_links: info
    absolute_links: warn
    anchors: warn
  nav:
    omitted_files: warn
    not_found: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
      # GitHub's heading anchors, so that the pages' #links work on GitHub and in the site.
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # Google-style sections (Args:, Returns:, Attributes:) in Markdown docstrings; their
            # ## headings (LaneChangeEnv's "## Action Space", as in Gymnasium) stay headings.
            docstring_style: google
            docstring_options:
              ignore_init_summary: true
              # Args: also document keyword-only settings the signature spells as **kwargs.
              warn_unknown_params: false
              # Args: may name several parameters on one line ("sx_min, sx_max: the range"),
              # which griffe reads as one untyped name; the signature has their types.
              warn_missing_types: false
            extensions:
              # :mod:`x` and the like → links; the command line is documented by --help.
              - docs/_mkdocs/griffe_ext.py:SphinxRoles:
                  hidden: [planner.cli]
              - docs/_mkdocs/griffe_ext.py:LazyExports  # planner's PEP 562 __all__
            # What a module exports: its __all__, where it has one.
            filters: public
            show_if_no_docstring: true
            members_order: source
            merge_init_into_class: true
            show_root_heading: true
            show_root_full_path: true
            heading_level: 1
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_source: false
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            summary: true

nav:
  - Home: index.md
  - Design: DESIGN.md
  - The model and LaneChange-v0: environment.md
  - The planner: planner.md
  - Personalization: personalization.md
  - RL agents: rl.md
  - Results: results.md
  - Performance: performance.md
  - Studies on a cluster: cluster.md
  - Limits: limits.md
  - Architecture: architecture.md
  - API reference:
      - The API reference: api.md
      - lc_env:
          - lc_env: reference/lc_env.md
          - lc_env.env: reference/lc_env.env.md
          - lc_env.vector: reference/lc_env.vector.md
          - lc_env.tracking: reference/lc_env.tracking.md
          - lc_env.trajectory: reference/lc_env.trajectory.md
          - lc_env.families: reference/lc_env.families.md
          - lc_env.optimum: reference/lc_env.optimum.md
          - lc_env.profiles: reference/lc_env.profiles.md
          - lc_env.actions: reference/lc_env.actions.md
          - lc_env.observation: reference/lc_env.observation.md
          - lc_env.scoring: reference/lc_env.scoring.md
          - lc_env.gap_acceptance: reference/lc_env.gap_acceptance.md
          - lc_env.scenarios: reference/lc_env.scenarios.md
          - lc_env.rendering: reference/lc_env.rendering.md
          - lc_env.constants: reference/lc_env.constants.md
          - lc_env.bounds: reference/lc_env.bounds.md
          - lc_env.validation: reference/lc_env.validation.md
          - lc_env.extras: reference/lc_env.extras.md
      - planner:
          - planner: reference/planner.md
          - planner.catalog: reference/planner.catalog.md
          - planner.inference: reference/planner.inference.md
          - planner.oracle: reference/planner.oracle.md
          - planner.datasets: reference/planner.datasets.md
          - planner.personalization: reference/planner.personalization.md
          - planner.training: reference/planner.training.md
          - planner.agents: reference/planner.agents.md
          - planner.evaluation: reference/planner.evaluation.md
          - planner.perf: reference/planner.perf.md
          - planner.metrics: reference/planner.metrics.md
          - planner.decisions: reference/planner.decisions.md
          - planner.plotting: reference/planner.plotting.md
          - planner.animation: reference/planner.animation.md
          - planner.io: reference/planner.io.md
          - planner.arguments: reference/planner.arguments.md
          - planner.columns: reference/planner.columns.md
          - planner.limits: reference/planner.limits.md
          - planner.parallel: reference/planner.parallel.md
          - planner.ray_cluster: reference/planner.ray_cluster.md
          - planner.labels: reference/planner.labels.md
          - planner.tracking: reference/planner.tracking.md
          - planner.provenance: reference/planner.provenance.md
          - planner.reproducibility: reference/planner.reproducibility.md

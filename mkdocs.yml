# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` (or `mkdocs build`).
# tests/test_docs.py builds it with --strict: any warning (a broken link, a missing include,
# an unresolved reference) fails the tests.
site_name: psmc-cosim
site_description: Proxy-based sliding mode control as FMI 2.0/3.0 FMUs, co-simulated and checked against the paper
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false   # the built site opens from disk (python -m webbrowser site/index.html)

exclude_docs: |
  hooks/
  scripts/
  measured/*.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

hooks:
  - docs/hooks/generate.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null     # the docstrings are plain text with ``literal`` markup, not Google/NumPy sections
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2

markdown_extensions:
  - tables
  - attr_list
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

nav:
  - Home: index.md
  - Guides:
      - Quickstart: guides/quickstart.md
      - The paper's claims and the report: guides/claims.md
      - The explorable report: guides/report.md
      - Your own plant (a spec): guides/plant-spec.md
      - n degrees of freedom: guides/ndof.md
      - A robot from a URDF: guides/urdf.md
      - n-DOF FMUs: guides/fmus.md
      - Verdicts and their premises: guides/verdicts.md
      - Sweeps on Dask: guides/sweeps.md
      - Tuning: guides/tuning.md
      - FMUs in other tools: guides/other-tools.md
      - Install from a wheel, build folders: guides/install.md
      - Performance and how it was measured: guides/performance.md
      - Limits, errors and exit codes: guides/limits.md
      - Contributing and testing: guides/contributing.md
  - Reference:
      - Command line: reference/cli.md
      - Python API: reference/api.md
      - Spec formats: reference/specs.md
      - FMU variables: reference/fmus.md
      - Repository layout: reference/layout.md

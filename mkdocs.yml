# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` (or `mkdocs build`).
# tests/test_docs.py builds it with --strict: any warning (a broken link, a missing include,
# an unresolved reference) fails the tests.
site_name: psmc-cosim
site_description: Proxy-based sliding mode control as FMI 2.0/3.0 FMUs, co-simulated and checked against the paper
# No site_url and no repo_url: the project has no public address to give. A reader opens the site from
# disk, so its links stay inside it: the header's repository link and every mention of a file
# (`examples/plants/arm2.toml`) or folder open the site's own source view, files/ (docs/hooks/offline.py,
# docs/hooks/source_view.py: the checkout's tracked files, with their text). Once the project is
# published, set both here, and drop the repo_url line of offline.py's on_config.
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false   # the built site opens from disk (python -m webbrowser site/index.html)

exclude_docs: |
  hooks/
  scripts/
  overrides/
  measured/*.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

hooks:
  - docs/hooks/generate.py
  - docs/hooks/maths.py      # $LaTeX$ -> MathML at build time (latex2mathml); nothing typeset in the browser
  - docs/hooks/api.py        # the summary table of each API page, from the members its ::: blocks list
  - docs/hooks/offline.py    # file mentions linked into the site's source view, the 404 page's links relative, the version

theme:
  name: material
  custom_dir: docs/overrides   # the repository link without the GitHub API call for stars and forks
  font: false                  # the system's fonts: no request to a font service
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

plugins:
  - search
  - offline                    # search works from file:// (the index inlined as a script)
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # Google-style sections (Args:, Returns:, Raises:) become tables; a docstring without
            # them renders as the plain text it is (``literal`` markup is Markdown code too).
            docstring_style: google
            docstring_section_style: table
            docstring_options:
              ignore_init_summary: true
              warn_unknown_params: true     # an Args: entry naming no parameter fails the build
              warn_missing_types: false     # array-likes and objects stay unannotated
            merge_init_into_class: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            show_if_no_docstring: true        # a public name without a docstring is listed, never hidden
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_labels: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            summary: false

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
  - pymdownx.arithmatex:
      generic: true             # \( \) and \[ \] in spans and divs, converted to MathML by docs/hooks/maths.py

extra:
  # Material's offline plugin would add this shim from a CDN; the copy vendored here (MIT, its
  # licence beside it) lets the search's Web Worker run from file:// without any request.
  polyfills:
    - assets/vendor/iframe-worker/shim.js

# Labels are the pages' own titles (mkdocs takes each page's first heading): they cannot differ.
nav:
  - Getting started:
      - index.md
      - guides/quickstart.md
      - guides/install.md
      - gallery.md
  - Guides:
      - guides/claims.md
      - guides/report.md
      - guides/plant-spec.md
      - guides/ndof.md
      - guides/urdf.md
      - guides/verdicts.md
      - guides/sweeps.md
      - guides/tuning.md
      - guides/fmus.md
      - guides/other-tools.md
      - guides/limits.md
  - Concepts:
      - concepts/loop.md
      - concepts/controller.md
      - concepts/bounds.md
      - concepts/ndof.md
      - concepts/proofs.md
  - Reference:
      - reference/cli.md
      - reference/api/index.md
      - reference/api/cosim.md
      - reference/api/plants.md
      - reference/api/robots.md
      - reference/api/analysis.md
      - reference/api/sweep.md
      - reference/api/tune.md
      - reference/api/report.md
      - reference/api/errors.md
      - reference/specs.md
      - reference/fmus.md
      - reference/layout.md
      - guides/performance.md
      - guides/contributing.md
      - changelog.md
      - citing.md

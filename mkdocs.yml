# The documentation site: python -m mkdocs build --strict (docs/index.md, "Building this site")
site_name: gearcosim
site_description: Fault-aware gear mesh stiffness, gearbox dynamics and FMI co-simulation units
docs_dir: docs
site_dir: site
theme:
  name: readthedocs
nav:
  - Home: index.md
  - Installation: install.md
  - Commands: usage.md
  - Mesh stiffness: stiffness.md
  - Gearbox dynamics: dynamics.md
  - Diagnostic report: report.md
  - Fault datasets: datasets.md
  - FMUs: fmus.md
  - Library use: library.md
  - Parameters: parameters.md
  - Examples: examples.md
  - Validation: validation.md
  - Architecture: architecture.md
  - Development: development.md
  - API reference: api.md
markdown_extensions:
  - tables
  - fenced_code
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
validation:
  # every link between the pages must resolve; links from a page into the source tree are
  # written as code spans, not links
  links:
    not_found: warn
    anchors: warn

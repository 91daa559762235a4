# The user guide: `mkdocs build --strict` (CI: .ci/run) or `mkdocs serve`; deps: pip install '.[docs]'
site_name: ompl-mamp
site_description: Optimized, kinematically feasible multi-agent motion planning for tractor-trailers
docs_dir: docs
strict: true
nav:
  - Home: index.md
  - Design: design.md
  - Plan viewer: viewer.md
  - File formats: formats.md
  - API reference: api.md
  - Benchmark results:
      - Reduced reproduction: results/README.md
      - Step 1 at fleet scale (issue 10): results/fleet.md
      - Step 2 at scale (issue 11): results/step2.md
      - Report (tables and figures): results/report.md
      - CL-CBS instances: results/clcbs-sample/README.md
      - CL-CBS against our car: results/clcbs-compare/README.md
      - OMPL planners in the coordinator: results/ompl-coordinators.md
      - Reliability (issue 13): results/reliability.md
theme:
  name: mkdocs
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 3
            docstring_style: google
            merge_init_into_class: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

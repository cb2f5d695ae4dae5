# The documentation site: `make docs` (mkdocs build --strict) writes it to site/.
# Everything it needs is installed with `pip install -e ".[docs]"`; the build and the site use no
# network (no web fonts, no MathJax: formulas are plain text).
site_name: gaitopt
site_description: Minimum-energy periodic running and walking gaits for biped robots
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false              # the system's fonts: no request to Google Fonts
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

# docs/config.md is generated from src/gaitopt/config.py (src/gaitopt/configdoc.py) at build time
hooks:
  - docs/hooks/config_reference.py

exclude_docs: |
  hooks/

nav:
  - Home: index.md
  - Usage: usage.md
  - Configuration reference: config.md
  - Your robot and gait: robots.md
  - "Gaits: phases and double support": gaits.md
  - "Feet: points and flat soles": feet.md
  - "Drives: what the motors must deliver": drives.md
  - Method: method.md
  - The paper's adjoint solver: adjoint.md
  - Replay and stability: replay.md
  - "Sweeps: speeds, steps, robots": sweeps.md
  - Benchmarks: benchmarks.md
  - Architecture: architecture.md
  - Python API: api.md

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - def_list
  - footnotes
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      use_pygments: true
  - pymdownx.inlinehilite

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn

site_name: coopdyn
site_description: Dynamics of cooperative robot arms holding rigid, flexible and articulated objects
repo_url: ""
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
extra_javascript:
  - javascripts/mathjax.js
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            members_order: source
            show_root_heading: true
            heading_level: 2
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Theory: theory.md
  - System files: schema.md
  - Tutorials:
      - 1. Rigid box and internal force: tutorials/rigid.md
      - 2. Flexible beam and vibration: tutorials/flexible.md
      - 3. Articulated object and vibration suppression: tutorials/articulated.md
      - 4. Two UR5 arms holding a 3D beam: tutorials/spatial.md
  - API reference: api.md
  - Developers:
      - Architecture: dev/architecture.md

site_name: cmn_taichi
site_description: The Coarse Map Navigator (CMN) with Taichi kernels
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
validation:
  links:
    anchors: warn
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guides:
      - The command line: cli.md
      - Every command and option: cli-reference.md
      - The Python API: python-api.md
      - Your own data: own-data.md
      - Habitat's scenes and episodes: habitat.md
      - A real robot's terms: real-robot.md
      - The paper reproduced, here or on a cluster: reproduce.md
  - Concepts:
      - The world the robot lives in: world.md
      - Panoramas, the Taichi ray caster: raycaster.md
      - Navigation and evaluation: navigation.md
      - Perception and Task CI: perception.md
      - Hand-drawn maps: hand-drawn.md
      - MCSE: mcse.md
  - Results:
      - The paper's tables, from the run folders: paper-tables.md
      - Results and variants: results.md
      - Benchmarks: benchmarks.md
  - API reference: api.md
  - Development: development.md

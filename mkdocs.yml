site_name: mjlander
site_description: A MuJoCo 6-DOF sandbox for powered descent and landing on the Moon and Mars
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: dark}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: light}
plugins:
  - search
extra_css:
  - stylesheets/extra.css
hooks:
  - docs/hooks.py
exclude_docs: |
  *.py
  __pycache__/
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - User guide:
      - Getting started: getting-started.md
      - Scenarios: scenarios.md
      - Writing a controller: tutorial.md
      - Controller plugins: controllers.md
      - Campaigns, local and Ray: campaigns.md
      - Fault injection: faults.md
      - Terrain and landing sites: terrain.md
      - Sensors and navigation: sensors.md
      - Recordings: recordings.md
      - Gymnasium environments: gym.md
      - Guidance baselines: baselines.md
      - Regression with goldens: golden.md
  - Reference:
      - Scenario keys: scenario-keys.md
      - Plugin API: api.md
      - Accuracy and performance: accuracy.md
      - Validation: validation.md
      - Layout: layout.md
  - Reports:
      - Pontani 2023 campaign: reports/pontani2023_mc.md
      - Canuto 2013 campaign: reports/canuto2013_mc.md
      - Cortés-Martínez 2021 campaign: reports/cortes2021_mc.md
      - Guidance baselines: reports/guidance_baselines.md
      - Faults: reports/faults.md
      - Terrain: reports/terrain.md
      - Goldens: reports/golden.md
      - Robustness: reports/robustness.md
      - Sensors: reports/sensors.md

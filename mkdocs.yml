# The documentation site: the pages of docs/ and an API reference built from the docstrings.
#   .venv/bin/mkdocs build --strict -d /tmp/site     (CI runs this; the packages: the `docs` extra)
#   .venv/bin/mkdocs serve                           (a live preview while editing)
site_name: beamroute
site_description: Interference-aware path planning for mobile robots in mmWave multi-cell networks
docs_dir: docs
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
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
            heading_level: 2
nav:
  - Home: index.md
  - Concepts: concepts.md
  - Reproduction: reproduction.md
  - Channels: channels.md
  - Formats: formats.md
  - Floors: floors.md
  - Fleets: fleet.md
  - The auto solver: auto.md
  - Engines: engines.md
  - The plan page: report.md
  - Operations: operations.md
  - Service: service.md
  - Fleet link: fleet_link.md
  - Model specification: spec.md
  - Development: development.md
  - Design:
      - Architecture: design/architecture.md
      - CP-SAT engine: design/cpsat.md
      - Heuristic: design/lns.md
      - Lower bounds: design/bounds.md
      - Charging stops: design/charging.md
      - Errors: design/errors.md
  - API:
      - beamroute: api/beamroute.md
      - beamroute.instance: api/beamroute.instance.md
      - beamroute.network: api/beamroute.network.md
      - beamroute.channel: api/beamroute.channel.md
      - beamroute.channel_models: api/beamroute.channel_models.md
      - beamroute.conflicts: api/beamroute.conflicts.md
      - beamroute.evaluate: api/beamroute.evaluate.md
      - beamroute.solvers.api: api/beamroute.solvers.api.md
      - beamroute.objective: api/beamroute.objective.md

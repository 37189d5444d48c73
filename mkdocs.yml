site_name: mavreact
site_description: A Python MAVLink ground station and quadrotor SITL flown by a reactive position controller
docs_dir: docs
exclude_docs: |
  gen/
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.arithmatex:
      generic: true
validation:
  links:
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen/gen_pages.py
nav:
  - Home: index.md
  - Getting started:
      - Connecting ground tools: connecting.md
      - The command line: usage.md
  - Flying:
      - Missions: missions.md
      - Mission file rules: mission-file-rules.md
      - Vehicle modes and failsafes: modes.md
      - Geofence and rally points: geofence.md
      - Payload: payload.md
      - Services: services.md
      - Estimation and sensor faults: estimation.md
      - Weather and motor failures: weather.md
      - Campaigns (many flights, Dask): campaigns.md
      - Faults and what the vehicle does: faults.md
      - Fleets (zenoh): fleets.md
      - Flying a fleet over the bus: bus/fleet.md
      - Bus security: bus/security.md
      - Signing: signing.md
  - Engineering:
      - Architecture: architecture.md
      - Design: design.md
      - Robustness: robustness.md
      - Performance: performance.md
      - Results against the paper: results.md
      - Extending: extending.md
      - Contributing: contributing.md
  - Reference:
      - Command line: reference/cli.md
      - Parameters: reference/parameters.md
      - Mission commands: reference/mission-commands.md
  - The paper:
      - About these copies: paper/index.md
      - Reactive-based position control: paper/reactive-position-control-quadrotor.md
      - Notes on the paper: paper/NOTES.md

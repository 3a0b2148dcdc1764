# The documentation site: `mkdocs build --strict` (scripts/test runs it) writes it to site/.
site_name: Facing
site_description: Which way each person in a robot's camera view faces, and where to drive to see their face.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false  # no web fonts fetched: the site reads the same offline, beside a robot
  features:
    - navigation.sections
    - content.code.copy
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
nav:
  - Home: index.md
  - Serving:
      - One frame over REST: serving.md
      - Streams over a WebSocket: streams.md
      - The stream's protocol: stream-protocol.md
      - The planner: planner.md
      - The Python client: client.md
  - Robots: robots.md
  - Configuration:
      - Configuration: configuration.md
      - Detectors and routes: routes.md
      - Settings reference: settings.md
      - Hardware: providers.md
  - Deployment:
      - Docker, podman, CUDA, Kubernetes: deployment.md
      - Limits: limits.md
  - Benchmarks:
      - Running them: measuring.md
      - The results: benchmarks.md
      - Variants declared before they were measured: variants.md
      - The simulated home: home.md
      - The restructures' records: restructure.md
  - Training: training.md
  - Reference:
      - The angle convention: orientation.md
      - The HTTP API: api.md
      - Architecture: architecture.md
      - Development: development.md
      - The tests' record: testing.md

# API reference and guides: `make docs` (mkdocs build --strict) writes site/.
site_name: mesc
site_description: Multi-robot pursuit-evasion games with a modified extremum seeking controller
docs_dir: docs
site_dir: site
strict: true
nav:
  - Scenarios: scenarios.md
  - Monte Carlo: montecarlo.md
  - Tuning: tuning.md
  - Robustness: robustness.md
  - Extensions: extensions.md
  - Plug-ins: plugins.md
  - Environments: envs.md
  - Robotics tools: robotics.md
  - Interpretation: interpretation.md
  - API reference:
      - Overview: api.md
      - Scenarios and parameters: api-scenarios.md
      - Simulation and metrics: api-simulation.md
      - Runs, sweeps and outputs: api-outputs.md
validation:
  # the guides link to files of the repository outside docs/ (examples/, src/): not pages
  links:
    not_found: info
    unrecognized_links: info
    absolute_links: info
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true

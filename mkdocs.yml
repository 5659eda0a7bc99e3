site_name: walktune
site_description: Tune every gain of a humanoid walking controller with gradient-free optimisers in MuJoCo.
docs_dir: docs
site_dir: site
strict: true
dev_addr: 127.0.0.1:8000
theme:
  name: mkdocs
markdown_extensions:
  - tables
  - toc:
      permalink: true
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Usage: usage.md
  - Tasks and objectives: tasks.md
  - Robust by default: robust.md
  - The live dashboard: dashboard.md
  - Design: design.md
  - The engine: engine.md
  - Results:
      - The walking envelope: results/envelope.md
      - Where tuning pays: results/tasks.md
      - Comparing the optimisers: results/campaigns.md
      - Validation: results/validation.md
      - Multi-fidelity search: results/fidelity.md
  - Performance: performance.md
  - Known limitations: limitations.md
  - Safety: safety.md
  - Deploying gains to a robot: deploy.md
  - Development: development.md
# Data beside the pages (benchmark outputs, campaign reports), kept in the repository, not pages.
exclude_docs: |
  envelope/**/*.md
  results/*/report/*.md
  *.sqlite
  results/held-out/*.md
  results/fidelity*/*.md
  validation/README.md
  results/robust-by-default/*.md
  results/robust-by-default-budget80/*.md
  results/robust-by-default-final/*.md
  results/robust-by-default-final-seed1/*.md
  results/robust-by-default-final-seed2/*.md
  results/robust-by-default-qp-limits/*.md
  results/robust-by-default-qp-limits-seed1/*.md
  results/robust-by-default-swing/*.md
  results/robust-by-default-swing-seed1/*.md
  results/verdict-shipped/*.md
  results/heading-loop/*.md
  results/robust-by-default-heading-loop/*.md
  results/robust-by-default-heading-loop-seed1/*.md
  results/robust-by-default-two-stance/*.md
  results/robust-by-default-two-stance-seed1/*.md
  results/robust-by-default-ergocub/*.md
  results/robust-by-default-fast/*.md
  results/robust-by-default-short-ds/*.md
  results/robust-by-default-short-ds-seed1/*.md
  results/robust-by-default-unseen/*.md
  results/robust-by-default-unseen-seed1/*.md
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn

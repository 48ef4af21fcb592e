site_name: wellclear
site_description: Monte Carlo evaluation of small-UAS collision avoidance
docs_dir: docs
theme:
  name: readthedocs
# A broken link or anchor is a warning, and `mkdocs build --strict` (tests/test_docs.py) fails on it.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
exclude_docs: |
  *.py
  findings/
nav:
  - Home: index.md
  - User guide: guide.md
  - Command reference: cli.md
  - Run directory and CSV columns: run-directory.md
  - Encounter models: encounter-models.md
  - Equipages: equipages.md
  - External planners (protocol): external-protocol.md
  - NASA DAIDALUS equipage: daidalus.md
  - Cluster and object storage: cluster.md
  - Faults and what survives them: faults.md
  - DAIDALUS and Tacview: interop.md
  - What a command may replace; the .daa dialects: overwrite-and-import.md
  - Performance: performance.md
  - Findings: findings.md
  - What a flight measures (issue 23 A-C): flight-measures.md
  - Guidance inside the autopilot: guidance.md
  - Design decisions: design.md
  - Development: development.md
  - The typed main path: typing.md
  - Planner tuning: tuning.md
  - Aerosonde fidelity: fidelity.md
  - Skywalker X8: x8.md
  - Flight error budget: error-budget.md

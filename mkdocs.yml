# The documentation site: `pip install -e ".[docs]" && mkdocs build --strict` (or `mkdocs serve`).
site_name: rllib-cohet
site_description: CoHet and HetGPPO for heterogeneous multi-agent RL on VMAS, as a Ray RLlib plugin.
docs_dir: docs
site_dir: site
theme:
  name: readthedocs
extra_css:
  - css/extra.css
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
# --strict turns every warning into a failure: broken links and anchors, and pages missing
# from the navigation below.
validation:
  omitted_files: warn
  absolute_links: warn
  # results.md (written by the campaign's report) links the folder reproduce/, which GitHub
  # shows as a listing and mkdocs cannot check: reported, not failed.
  unrecognized_links: info
  anchors: warn
  not_found: warn
# Not pages: the example task's code and the campaign's records (linked or served as files).
exclude_docs: |
  examples/results/
# Pages that are files of the campaign's records (each also quoted inside results.md): built,
# reachable by link, not in the navigation.
not_in_nav: |
  reproduce/**/report.md
nav:
  - Home: index.md
  - Using it:
      - Configuration: configuration.md
      - Configuration reference: configuration_reference.md
      - Environments and your own task: environments.md
      - Algorithms: algorithms.md
      - Sampling and callbacks: sampling.md
      - Tune searches: beta_search.md
      - Cluster and faults: cluster.md
      - Running on a GPU: gpu.md
      - Evaluation and results: evaluation.md
  - The paper:
      - Reproducing the paper: reproducing.md
      - Results: results.md
      - Reference profile: reference_profile.md
      - Earlier sweep (project profile): results_project_profile.md
      - Earlier sweep, 48k tables: reproduce_project_48k/tables.md
      - Earlier sweep, sampling 200k tables: reproduce_sampling_200k/tables.md
  - Performance:
      - Current figures: performance.md
      - GPU check: gpu_check.md
      - History: performance_history.md
  - Design: design.md
  - Development: development.md

site_name: safeplan
site_description: Hamilton-Jacobi reachability predictions of people (BA-FRS) and safe receding-horizon planning around them
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.arithmatex:
      generic: true

plugins:
  - search
  - mkdocs-jupyter:
      execute: false
      include: ["notebooks/*.ipynb"]
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_signature_annotations: true
            separate_signature: false
            merge_init_into_class: true
            filters: ["!^_"]

validation:
  nav:
    omitted_files: info
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Getting started: getting_started.md
  - Guide:
      - The level-set solver: guide/solver.md
      - Predicting people: guide/predictors.md
      - "BA-FRS numerics": guide/bafrs_numerics.md
      - Prediction analysis: guide/analysis.md
      - Planners: guide/planners.md
      - The closed loop: guide/closed_loop.md
      - Scenario files: guide/scenarios.md
      - Sweeps: guide/sweeps.md
      - Recorded pedestrians: guide/recorded.md
      - Prediction cache: guide/prediction_cache.md
      - Predicting real people: guide/real_people.md
  - Notebooks:
      - Prediction analysis: notebooks/prediction_analysis.ipynb
      - Closed loop, misspecified goal: notebooks/closed_loop_misspecified_goal.ipynb
      - Spline vs NLP planner: notebooks/spline_vs_nlp.ipynb
  - API reference:
      - api/index.md
      - "reach: level sets": api/reach_solver.md
      - "reach: predictors": api/reach_predictors.md
      - "reach: real people": api/reach_real_people.md
      - "reach: people models and beliefs": api/reach_people.md
      - "reach: prediction analysis": api/reach_analysis.md
      - "safeplan: robot and planners": api/safeplan_planning.md
      - "safeplan: closed loop": api/safeplan_closed_loop.md
      - "safeplan: sweeps and recorded data": api/safeplan_sweeps.md
  - Results:
      - results/index.md
      - Level-set solver: results/bench_reach.md
      - hj_reachability comparison: results/peer_hj_reachability.md
      - BA-FRS prediction: results/bench_predict.md
      - BA-FRS default belief grid: results/bench_bafrs_defaults.md
      - BA-FRS symmetry cache: results/bench_cache.md
      - BA-FRS resolution study: results/study_bafrs_resolution.md
      - BA-FRS xy margin study: results/study_bafrs_xy_margin.md
      - Bayesian predictor: results/bench_bayes.md
      - Prediction analysis: results/bench_analysis.md
      - Planners: results/bench_planners.md
      - Planners, horizon 2 s: results/bench_planners_h2.md
      - Closed-loop step: results/bench_closed_loop.md
      - Closed-loop step, crowd: results/bench_closed_loop_crowd.md
      - Sweep throughput: results/bench_sweep.md
      - Recorded sweep throughput: results/bench_sweep_recorded.md
      - Recorded sweep throughput, spline: results/bench_sweep_recorded_spline.md
      - "The paper's result, closed loop": results/compare_misspecified_goal.md
      - Comparison sweep: results/sweep.md
      - "Real people: prediction (leave one scene out)": results/prediction.md
      - "Real people: calibrated closed loop": results/recorded_closed_loop.md
  - Data and credits: credits.md

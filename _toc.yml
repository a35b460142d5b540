format: jb-book
root: book/intro
parts:
  - caption: The algorithms
    chapters:
      - file: book/01_walker2d
        sections:
          - file: notebooks/01_walker2d
      - file: book/02_ddpg
        sections:
          - file: notebooks/02_ddpg
      - file: book/03_twin_critics
        sections:
          - file: notebooks/03_twin_critics
      - file: book/04_sac
        sections:
          - file: notebooks/04_sac
      - file: book/05_action_bounds
        sections:
          - file: notebooks/05_action_bounds
  - caption: Results and practice
    chapters:
      - file: book/06_experiments
        sections:
          - file: notebooks/06_experiments
      - file: book/07_pitfalls
      - file: book/08_performance
      - file: book/bibliography

# The same gates as CI (.ci/run), run from the project's own environment: no hook downloads
# anything (`pip install -e ".[test]"` brings ruff and mypy). Install with `pre-commit install`.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff (lint, import order, complexity)
        entry: ruff check
        language: system
        types: [python]
      - id: mypy
        name: mypy (src/beamroute)
        entry: mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: fast-tests
        name: pytest fast tier
        entry: python -m pytest -q -m "not slow" -x
        language: system
        pass_filenames: false
        stages: [pre-push]

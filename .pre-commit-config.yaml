# Lint and type checks before each commit (`pre-commit install` once, in the project's venv).
# Local hooks: they run the ruff and mypy installed by the `test` extra, no download needed.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: python -m ruff check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (the modules listed in pyproject.toml)
        entry: python -m mypy
        language: system
        types: [python]
        pass_filenames: false

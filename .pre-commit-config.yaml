# The same checks as CI (.ci/run): ruff lint and ruff format. Install with
#   pip install pre-commit && pre-commit install
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --fix
        language: system
        types: [python]
        files: ^(src|tests|benchmarks)/
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types: [python]
        files: ^(src|tests|benchmarks|docs/figures)/

# The same checks as `make lint typecheck`, run from the project's venv (`make setup`), so no
# hook repository is downloaded. Install once with `.venv/bin/pre-commit install`.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check
        language: system
        types: [python]
        files: ^(src|tests|benchmarks|examples|tools)/
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check
        language: system
        types: [python]
        files: ^(src|tests|benchmarks|examples|tools)/
      - id: mypy
        name: mypy (strict on src)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        files: ^src/
      - id: import-direction
        name: lint-imports (the layers of .importlinter)
        entry: .venv/bin/lint-imports --no-cache
        language: system
        pass_filenames: false
        files: ^src/

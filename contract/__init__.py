"""What the two stages hand each other, owned by neither: `derive/` writes a derived model's
manifest (`contract.manifest`), `runtime/` reads it. Either stage may import this package;
it imports neither (the import contracts in pyproject.toml, checked in CI by `lint-imports`).
"""

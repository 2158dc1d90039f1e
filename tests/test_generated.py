"""The committed models in `generated/` are what the derivation makes today, byte for byte,
and the derivation is reproducible."""

from __future__ import annotations

from pathlib import Path

import pytest

from derive.compiler import DEFAULT_MODELS, DEFAULT_MODES, derive_model

GENERATED = Path(__file__).resolve().parents[1] / "generated"
COMMITTED = {f"{v}_n{DEFAULT_MODES}": (v, DEFAULT_MODES) for v in DEFAULT_MODELS}


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def assert_same_tree(got: Path, expected: Path):
    a, b = files(got), files(expected)
    assert sorted(a) == sorted(b), f"files differ: {sorted(a)} vs {sorted(b)}"
    differ = [name for name in a if a[name] != b[name]]
    assert not differ, f"{got} and {expected} differ in {differ}"


def test_generated_holds_the_default_models():
    assert GENERATED.is_dir(), "generated/ is missing: run `python -m derive`"
    present = sorted(p.name for p in GENERATED.iterdir() if p.name not in {".gitkeep",
                                                                        ".gitignore"})
    assert present == sorted(COMMITTED), "generated/ should hold exactly the default models"


@pytest.mark.parametrize("name", sorted(COMMITTED))
def test_generated_equals_fresh_derivation(name, tmp_path):
    committed = GENERATED / name
    assert committed.is_dir(), f"{committed} is missing: run `python -m derive`"
    vehicle, modes = COMMITTED[name]
    fresh = tmp_path / name
    derive_model(vehicle, modes, fresh)
    assert_same_tree(committed, fresh)


def test_derivation_is_reproducible(tmp_path):
    """Two derivations, and a derivation over an existing folder, give the same bytes."""
    first, second = tmp_path / "a" / "half6_n4", tmp_path / "b" / "half6_n4"
    derive_model("half6", 4, first)
    derive_model("half6", 4, second)
    assert_same_tree(first, second)
    derive_model("half6", 4, first)  # replaces the folder in place
    assert_same_tree(first, second)
    assert sorted(p.name for p in first.parent.iterdir()) == ["half6_n4"], "left-overs"


def test_any_folder_name_is_derived_into(tmp_path, monkeypatch):
    """The work folder beside the target gets a random name; for a target named `model`
    whose random part starts with `c` the path holds `model.c`, the file CasADi writes, which
    it refuses. Whatever the random part, the derivation lands."""
    import tempfile

    monkeypatch.setattr(tempfile, "_get_candidate_names", lambda: iter(["c0ffee", "c0ffef"]))
    derive_model("quarter", 1, tmp_path / "model")
    assert (tmp_path / "model" / "model.c").exists()

"""The kernels' disk cache is keyed by the whole package's source, so that an edit of a kernel in
one module recompiles the kernels of other modules that inline it (numba alone would not)."""

from pathlib import Path

import numba

from ppc_flight.util import jit


def _tree(root: Path, rollout: str) -> Path:
    (root / "sub").mkdir(parents=True, exist_ok=True)
    (root / "reward.py").write_text("from .sub.rollout import step\n")
    (root / "sub" / "rollout.py").write_text(rollout)
    (root / "notes.txt").write_text("not source")
    return root


def test_the_digest_changes_with_any_source_file_and_only_with_source(tmp_path):
    a = _tree(tmp_path / "a", "def step(x):\n    return x + 1\n")
    b = _tree(tmp_path / "b", "def step(x):\n    return x + 1\n")
    assert jit.source_digest(a) == jit.source_digest(b)
    (b / "notes.txt").write_text("other text")
    assert jit.source_digest(a) == jit.source_digest(b)
    (b / "sub" / "rollout.py").write_text("def step(x):\n    return x + 2\n")
    assert jit.source_digest(a) != jit.source_digest(b)


def test_the_cache_folder_is_the_packages_under_numba_cache_dir(tmp_path, monkeypatch):
    assert numba.config.CACHE_DIR == str(jit.cache_folder())
    assert Path(numba.config.CACHE_DIR).name == jit.source_digest()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert jit.cache_folder() == tmp_path / jit.source_digest()
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert jit.cache_folder() == tmp_path / "xdg" / "ppc-flight" / "numba" / jit.source_digest()

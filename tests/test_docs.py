"""The documentation is code that runs: the README's example, the tutorial's file, the site's
strict build, the generated configuration reference, and no work-log references."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ppc_flight.util import config_reference

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _python_blocks(markdown: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", markdown.read_text(), flags=re.S | re.M)


def _run_python(path: Path, cwd: Path) -> str:
    done = subprocess.run([sys.executable, str(path)], cwd=cwd, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_readme_example_runs_and_swings_the_pendulum_up(tmp_path):
    (block,) = _python_blocks(ROOT / "README.md")
    script = tmp_path / "example.py"
    script.write_text(block)
    success, time_to_upright = _run_python(script, tmp_path).split()
    assert success == "True" and 0.0 < float(time_to_upright) < 8.0


def test_tutorial_file_runs_as_written(tmp_path):
    blocks = _python_blocks(DOCS / "pages" / "tutorial.md")
    assert blocks[0].startswith('"""my_problem.py')
    script = tmp_path / "my_problem.py"
    script.write_text("\n\n".join(blocks))
    out = _run_python(script, tmp_path)
    assert out.startswith("after 4 s: x = ")


def test_site_builds_strictly(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict",
                           "-f", str(DOCS / "mkdocs.yml"), "-d", str(tmp_path / "site")],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "site" / "reference" / "config" / "index.html").is_file()


def test_every_config_field_has_its_doc():
    assert config_reference.undocumented() == []


def test_config_reference_page_is_the_generated_one():
    page = DOCS / "pages" / "reference" / "config.md"
    assert page.read_text() == config_reference.reference_markdown(), (
        "regenerate it: python -m ppc_flight.util.config_reference > docs/pages/reference/config.md")


#: folders that hold no text of the project
_SKIPPED = {".git", ".venv", "build", "out", "__pycache__", ".pytest_cache", "site"}


def _project_files():
    for folder, subfolders, files in os.walk(ROOT):
        subfolders[:] = [d for d in subfolders if d not in _SKIPPED and not d.endswith(".egg-info")]
        for name in files:
            path = Path(folder) / name
            if path.suffix in {".py", ".md", ".toml", ".yml", ".yaml", ".txt", ".cfg", ""}:
                yield path


def test_no_work_item_numbers_in_the_repository():
    pattern = re.compile(r"\b(issue|ticket|PR) ?#?\d+", re.I)
    hits = []
    for path in _project_files():
        try:
            text = path.read_text()
        except (UnicodeDecodeError, OSError):
            continue
        hits += [f"{path.relative_to(ROOT)}:{n}" for n, line in enumerate(text.splitlines(), 1)
                 if pattern.search(line)]
    assert hits == []


@pytest.mark.slow
def test_results_page_generators_still_run(tmp_path):
    done = subprocess.run([sys.executable, str(ROOT / "experiments" / "results_pages.py"), "all",
                           "--quick", "--pages", str(tmp_path / "pages"), "--runs",
                           str(tmp_path / "runs")], cwd=tmp_path, capture_output=True, text=True,
                          timeout=1800)
    assert done.returncode == 0, done.stderr[-3000:]
    pages = sorted(p.name for p in (tmp_path / "pages").glob("*.md"))
    assert pages == ["budgets.md", "carhill.md", "compare-carhill-hard.md", "compare-carhill.md",
                     "compare-f16.md", "compare-pendulum.md", "f16-flight.md", "f16-robustness.md",
                     "performance.md"]
    for name in pages:
        text = (tmp_path / "pages" / name).read_text()
        assert ("| command | `ppc-flight " in text or "| command | `python experiments/" in text) \
            and "| commit |" in text

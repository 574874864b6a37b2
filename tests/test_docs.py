"""The docs say what the code does: listed names match the registries, named paths exist.

Each list of names in the README and ``docs/ARCHITECTURE.md`` starts with a
label that names its registry, e.g. "Methods (`saliency.METHODS`): `scs`, ...",
and ends at the sentence's full stop; the test imports the registry the
label names and compares. Every repository path a doc names in backticks
must exist, and every ``docs/PROTOCOL.md §N`` mention in the repository must
name a section of that file.
"""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.paths import REPO

DOCS = ("README.md", *sorted(str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md")))
LISTS = {
    "README.md": ("saliency.METHODS", "metrics.METRIC_NAMES", "datasets.registry.DATASET_SPECS"),
    "docs/ARCHITECTURE.md": ("saliency.METHODS", "metrics.METRIC_NAMES",
                             "datasets.registry.DATASET_SPECS"),
}
"""Doc -> the registries whose full list it gives."""
GENERATED = ("reports/runs/",)
"""Paths the docs name that runs create (git-ignored), so absent from a clone."""
NUMBER_WORDS = {word: n for n, word in enumerate(
    "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen "
    "fifteen sixteen seventeen eighteen nineteen twenty".split())}
SKIPPED_DIRS = {".git", ".venv", "build", "__pycache__", ".pytest_cache", ".ruff_cache",
                ".benchmarks"}
PROTOCOL = "docs/PROTOCOL.md"


def _text(doc: str) -> str:
    return (REPO / doc).read_text(encoding="utf-8")


def _registry(dotted: str) -> tuple[str, ...]:
    module, _, name = dotted.rpartition(".")
    return tuple(getattr(importlib.import_module(module), name))


def _listed(text: str, dotted: str) -> list[str]:
    """The backticked names after the label of ``dotted``'s list, up to the full stop."""
    labels = re.findall(rf"\(`{re.escape(dotted)}`\):(.*?)\.(?:\s|$)", text, flags=re.DOTALL)
    assert len(labels) == 1, f"{len(labels)} lists labelled (`{dotted}`):"
    return re.findall(r"`([^`]+)`", labels[0])


@pytest.mark.parametrize(("doc", "dotted"),
                         [(doc, dotted) for doc, names in LISTS.items() for dotted in names])
def test_listed_names_are_the_registry(doc, dotted):
    listed = _listed(_text(doc), dotted)
    assert len(listed) == len(set(listed)), f"{doc}: {dotted} lists a name twice: {listed}"
    registry = _registry(dotted)
    assert set(listed) == set(registry), (
        f"{doc}'s list of {dotted}: missing {sorted(set(registry) - set(listed))}, "
        f"not registered {sorted(set(listed) - set(registry))}")


def test_listing_finds_a_name_left_out():
    text = "Methods (`saliency.METHODS`): `scs`, `rs`. More."
    assert _listed(text, "saliency.METHODS") == ["scs", "rs"]
    assert set(_listed(text, "saliency.METHODS")) != set(_registry("saliency.METHODS"))


@pytest.mark.parametrize("doc", ["README.md", "docs/ARCHITECTURE.md"])
def test_peer_counts_are_the_registry(doc):
    from saliency import METHODS

    counts = re.findall(r"\b(\w+)\s+peer\s+methods", _text(doc))
    numbers = [NUMBER_WORDS[word.lower()] for word in counts if word.lower() in NUMBER_WORDS]
    assert numbers, f"{doc} says nowhere how many peer methods there are"
    peers = [cls for cls in METHODS.values() if cls.__module__.startswith("saliency.peers")]
    assert set(numbers) == {len(peers)}, f"{doc}: {counts} peer methods"


@pytest.mark.parametrize("doc", DOCS)
def test_module_counts_are_the_folders(doc):
    for folder, word in re.findall(r"`([\w/]+)/`\s+is\s+(\w+)\s+modules", _text(doc)):
        modules = [p for p in (REPO / folder).glob("*.py") if p.name != "__init__.py"]
        assert NUMBER_WORDS[word] == len(modules), f"{doc}: `{folder}/` is {word} modules"


def _repo_paths(text: str) -> set[str]:
    """Backticked text that is a path inside the repository (first part a top-level entry)."""
    top = {p.name for p in REPO.iterdir() if p.name not in SKIPPED_DIRS}
    found = set()
    for token in re.findall(r"`([^`\s]+)`", text):
        if re.fullmatch(r"[\w.\-/]+", token) and "/" in token and token.split("/")[0] in top:
            found.add(token)
        elif token in top and "." in token:  # README.md, pyproject.toml
            found.add(token)
    return found


@pytest.mark.parametrize("doc", DOCS)
def test_named_paths_exist(doc):
    paths = _repo_paths(_text(doc))
    missing = sorted(p for p in paths
                     if not p.startswith(GENERATED) and not (REPO / p).exists())
    assert missing == [], f"{doc} names paths that do not exist: {missing}"


def test_path_check_sees_a_wrong_path():
    paths = _repo_paths("see `benchmarks/reference/` and `~/.cache/x` and `reports/runs/<RUN>/`")
    assert paths == {"benchmarks/reference/"}
    assert not (REPO / "benchmarks/reference").exists()


def _protocol_sections() -> set[str]:
    return set(re.findall(r"^## (\d+)\.", _text(PROTOCOL), flags=re.MULTILINE))


def _repository_texts() -> list[Path]:
    files = []
    for path in REPO.rglob("*"):
        parts = path.relative_to(REPO).parts
        if (path.suffix in {".py", ".md"} and not SKIPPED_DIRS.intersection(parts)
                and not path.relative_to(REPO).as_posix().startswith(GENERATED)
                and not any(part.endswith(".egg-info") for part in parts)):
            files.append(path)
    return files


def test_protocol_mentions_name_its_sections():
    sections = _protocol_sections()
    assert sections == {"1", "2", "3", "4", "5"}
    mentions = 0
    for path in _repository_texts():
        text = path.read_text(encoding="utf-8")
        where = path.relative_to(REPO)
        for section in re.findall(r"docs/PROTOCOL\.md\s+§\s*(\d+)", text):
            mentions += 1
            assert section in sections, f"{where}: docs/PROTOCOL.md §{section} does not exist"
        old = re.findall(r"(?<![/\w])PROTOCOL(?:\.md)?\s+§", text)
        assert old == [], f"{where}: a protocol section cited without its file, docs/PROTOCOL.md"
    assert mentions > 0


def test_readme_test_command_is_what_ci_runs():
    commands = [line.strip() for line in _text("README.md").splitlines()
                if line.startswith("    ") and "-m pytest" in line]
    assert len(commands) == 1, commands
    assert commands[0] in _text(".ci/run").splitlines()


def test_readme_python_example_runs(tmp_path):
    blocks = re.findall(r"```python\n(.*?)```", _text("README.md"), flags=re.DOTALL)
    assert len(blocks) == 1 and len(blocks[0].strip().splitlines()) <= 10
    result = subprocess.run([sys.executable, "-c", blocks[0]], capture_output=True, text=True,
                            cwd=tmp_path, check=False)
    assert result.returncode == 0, result.stderr
    printed = ast.literal_eval(result.stdout.strip())  # a dict of rounded floats
    assert set(printed) == {"auc", "nss", "lcc"}
    assert 0 <= printed["auc"] <= 1 and -1 <= printed["lcc"] <= 1

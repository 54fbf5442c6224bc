"""House rules for the tracked files: no text refers to how the work was organised.

A reader cannot tell what the number of a work session or of a tracker's issue meant: the docs
and comments name the date and the git commit of a figure or a change, or say what the work was
about, instead. The patterns and examples are built from pieces, so this file does not match them
itself.
"""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

_NUMBER = r"[\s-]*#?\d"
WORK_REFERENCE = re.compile(
    r"\b(?:" + "sess" + r"ions?" + "|" + "iss" + r"ues?" + r")" + _NUMBER, re.IGNORECASE
)
"""The word session or issue, singular or plural, any case, followed by a number (after spaces or a
hyphen, with or without '#'); the words in other senses (pytest's scope, `start_new_session`, a
DevTools session) are not followed by a number."""


def tracked_files(root: Path) -> list[Path]:
    """The files git tracks under `root` (its working-tree copies); skip outside a checkout."""
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=root,
                         capture_output=True, text=True)
    if top.returncode != 0 or Path(top.stdout.strip()).resolve() != root.resolve():
        pytest.skip("not a git checkout of the project (e.g. an installed wheel)")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=root, capture_output=True, check=True)
    return [root / name for name in out.stdout.decode().split("\0") if name]


def text_of(path: Path) -> str | None:
    """The file's text, or None for a binary file (NUL bytes, not UTF-8) or a missing one."""
    if path.is_symlink() or not path.is_file():
        return None
    data = path.read_bytes()
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def work_references(root: Path) -> list[str]:
    """'file:line: text' for every tracked text file's line that names a session or an issue."""
    hits = []
    for path in tracked_files(root):
        text = text_of(path)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), start=1):
            if WORK_REFERENCE.search(line):
                hits.append(f"{path.relative_to(root)}:{number}: {line.strip()}")
    return hits


SESSION, ISSUE = "sess" + "ion", "iss" + "ue"


@pytest.mark.parametrize("text", [
    f"measured in {SESSION} 3", f"{SESSION.title()} 14 (2026-12-17): what changed",
    f"{SESSION}s 14-16", f"{SESSION}s 1-2", f"the {SESSION}-13 recommendation",
    f"{SESSION} 5's recommendation", f"{SESSION} #3", f"{ISSUE} 10's targets",
    f"{ISSUE.upper()} 10", f"{ISSUE}s 10 and 11", f"{ISSUE} #12", f"({ISSUE} 11, item 5)",
])
def test_the_pattern_finds_a_reference_to_the_work(text):
    assert WORK_REFERENCE.search(text)


@pytest.mark.parametrize("text", [
    f'@pytest.fixture(autouse=True, scope="{SESSION}")', f"Popen(cmd, start_new_{SESSION}=True)",
    f"a DevTools {SESSION} of the browser", f"the {SESSION}'s tests", f"one {ISSUE} of the tracker",
    "measured at commit 115aba3 (2026-12-17)", r"latex_escape('#1 {x}')",
])
def test_the_pattern_spares_other_uses_of_the_words(text):
    assert not WORK_REFERENCE.search(text)


def test_a_tracked_file_with_a_reference_is_named_with_its_line(tmp_path):
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    subprocess.run(["git", "init", "-q"], cwd=tmp_path, check=True)
    (tmp_path / "NOTES.md").write_text(f"# Notes\n\nThe figure of {SESSION} 3.\n")
    (tmp_path / "clean.md").write_text("Measured at commit 115aba3 (2026-12-17).\n")
    (tmp_path / "picture.png").write_bytes(b"\x89PNG\0\0" + f"{SESSION} 3".encode())
    (tmp_path / "untracked.md").write_text(f"{ISSUE} 10\n")
    subprocess.run(["git", "add", "NOTES.md", "clean.md", "picture.png"], cwd=tmp_path,
                   check=True)
    assert work_references(tmp_path) == [f"NOTES.md:3: The figure of {SESSION} 3."]


def test_no_tracked_file_refers_to_a_session_or_an_issue():
    hits = work_references(ROOT)
    assert not hits, (
        "name the date and commit (or what the work was about) instead:\n" + "\n".join(hits)
    )

"""scripts/mutation_report.py's check that a scope's files are as at its recorded run
(`code_changed`, used by scripts/mutants.sh before a re-test or a resume, and by the report to
mark a scope stale): a change of whole comment lines, line for line, keeps the records; any other
change voids them. Plain Python and git, in a scratch repository."""

import importlib.util
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")

CODE = """/// The sum.
/// Of two numbers.
pub fn add(a: u32, b: u32) -> u32 {
    // plain
    a + b
}
"""


@pytest.fixture(scope="module")
def report():
    spec = importlib.util.spec_from_file_location("mutation_report", ROOT / "scripts" / "mutation_report.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def repo(tmp_path):
    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "a.rs").write_text(CODE)
    git("add", "a.rs")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    return tmp_path


def changed(report, repo, text):
    (repo / "a.rs").write_text(text)
    return report.code_changed("HEAD", ["a.rs"], root=repo)


def test_unchanged_and_reworded_comments_keep_the_records(report, repo):
    assert changed(report, repo, CODE) is False
    assert changed(report, repo, CODE.replace("/// Of two numbers.", "/// Of two u32s, wrapping never.")) is False
    assert changed(report, repo, CODE.replace("// plain", "// the plain sum")) is False


def test_code_and_line_shifts_void_the_records(report, repo):
    # a mutant as cargo-mutants writes it (an inline comment beside code)
    assert changed(report, repo, CODE.replace("a + b", "a - /* ~ changed by cargo-mutants ~ */ b")) is True
    # a comment line added or removed moves every mutant's line below it
    assert changed(report, repo, CODE.replace("/// Of two numbers.\n", "")) is True
    assert changed(report, repo, CODE.replace("// plain", "// plain\n    // and simple")) is True
    # a line of code turned into a comment, and a comment into code
    assert changed(report, repo, CODE.replace("    a + b", "    // a + b")) is True
    assert changed(report, repo, CODE.replace("// plain", "let _c = 0;")) is True


def test_an_unknown_commit_is_neither(report, repo):
    assert report.code_changed("0" * 40, ["a.rs"], root=repo) is None

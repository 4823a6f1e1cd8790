"""scripts/mutation_report.py's check that a scope's files are as at its recorded run
(`code_changed`, used by scripts/mutants.sh before a re-test or a resume, and by the report to
mark a scope stale): a change of whole comment lines, line for line, keeps the records; any other
change voids them. Plain Python and git, in a scratch repository."""

import shutil
import subprocess

import pytest
from conftest import load_script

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
    return load_script("mutation_report")


def git(repo, *args):
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=repo, check=True, capture_output=True)


def commit(repo, text):
    (repo / "a.rs").write_text(text)
    git(repo, "commit", "-qam", "next")


@pytest.fixture
def repo(tmp_path):
    git(tmp_path, "init", "-q")
    (tmp_path / "a.rs").write_text(CODE)
    git(tmp_path, "add", "a.rs")
    git(tmp_path, "commit", "-qm", "one")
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


def test_comment_lines_inside_strings_and_block_comments_are_code(report, repo):
    # a `//` line inside a multi-line string literal is the string's text
    text = CODE + 'pub const S: &str = "a\\\n// b";\n'
    commit(repo, text)
    assert changed(report, repo, text.replace("// b", "// c")) is True
    # so is one inside a raw string, and one inside a (nested) block comment is the comment's
    # text but follows no rule of ours: both count as changes
    for block in ['pub const R: &str = r#"x\n// b\n"#;\n', "/* a /* b */\n// b\n*/\n"]:
        base = CODE + block + "// tail\n"
        commit(repo, base)
        assert changed(report, repo, base) is False
        assert changed(report, repo, base.replace("// b", "// c")) is True, block
        # after the string or the block ends, back in code, a comment is a comment again
        assert changed(report, repo, base.replace("// tail", "// end")) is False, block
    # a char literal '"' does not open a string: the comment below it is a comment
    base = CODE + "pub const Q: char = '\"';\n// q\n"
    commit(repo, base)
    assert changed(report, repo, base.replace("// q", "// r")) is False


def test_a_comment_made_a_doc_comment_is_code(report, repo):
    assert changed(report, repo, CODE.replace("// plain", "/// plain")) is True
    assert changed(report, repo, CODE.replace("/// Of two numbers.", "// Of two numbers.")) is True
    assert changed(report, repo, CODE.replace("/// Of two numbers.", "//! Of two numbers.")) is True


def test_a_comment_inside_a_c_raw_string_is_code(report, repo):
    base = CODE + 'pub const C: &core::ffi::CStr = cr#"a\n// b\n"#;\n'
    commit(repo, base)
    assert changed(report, repo, base.replace("// b", "// c")) is True


def test_a_removed_line_that_looks_like_a_diff_header_is_code(report, repo):
    # `-- b` at column 0 would print as `--- b` in a diff, like a file header
    text = CODE.replace("    a + b", "-- b")
    assert changed(report, repo, text) is True


def test_doc_comments_are_code_where_clap_reads_them(report, repo):
    clap = "use clap::Parser;\n" + CODE
    commit(repo, clap)
    assert changed(report, repo, clap.replace("/// The sum.", "/// The total.")) is True
    assert changed(report, repo, clap.replace("// plain", "// the plain sum")) is False


def test_added_and_deleted_files(report, repo):
    (repo / "a.rs").unlink()
    assert report.code_changed("HEAD", ["a.rs"], root=repo) is True
    (repo / "a.rs").write_text(CODE)
    (repo / "b.rs").write_text("// new\n")
    assert report.code_changed("HEAD", ["a.rs", "b.rs"], root=repo) is True
    (repo / "b.rs").unlink()
    assert report.code_changed("HEAD", ["a.rs", "b.rs"], root=repo) is False


def test_an_unknown_commit_is_neither(report, repo):
    assert report.code_changed("0" * 40, ["a.rs"], root=repo) is None

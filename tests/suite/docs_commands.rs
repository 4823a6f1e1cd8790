//! Every command the documents show runs as shown: the README's `sh` blocks, and the `mfrl …`
//! commands of proofs/*.md (their `sh` blocks and their inline code), against the binary this test
//! suite builds (`CARGO_BIN_EXE_mfrl`), from the crate's root. And the README's command table
//! cannot drift from the CLI: every flag it shows is in its subcommand's `--help`, and every
//! subcommand has a row.
//!
//! What counts as a command:
//! - a line of a ```` ```sh ```` block (joined over `\` continuations, a trailing `# comment`
//!   removed): an mfrl command when it starts with `cargo run --release --`, `mfrl` or
//!   `target/release/mfrl`; otherwise it must be one of [`NOT_MFRL`], each with the reason it is
//!   not run;
//! - in proofs/*.md, an inline code span that starts with `mfrl` and holds a flag (`--…`). A span
//!   `mfrl SUBCOMMAND` without flags names a subcommand (checked to exist), and a span that reads
//!   like a command without its `mfrl` (`bench-learners --suite …`) or a run of flags alone
//!   (`--agents … --paths …`) fails: a reproduction is written whole.
//!
//! The substitutions, and the only ones:
//! - the prefix (`cargo run --release --`, `mfrl`, `target/release/mfrl`) becomes the binary;
//! - the value of every `--out` (written `DIR` in proofs/) becomes a fresh temporary folder,
//!   removed afterwards.
//!
//! Each command must exit 0, or 3 where its line's comment says `exits 3` (the a-posteriori checks
//! flag the answer, which is the documented point); with `--json`, stdout must be one JSON object.
//! A command that takes more than about 10 s is not run here: it is listed, with its measured time,
//! in scripts/doc-commands.sh, which runs them all (a README command listed there says so, with
//! its time, in its comment); this test checks that the script lists only documented commands,
//! each with its time, and that their flags exist. No command is skipped otherwise, and one run
//! here that takes over a minute is stopped and fails (it belongs in the script).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use serde_json::Value;

/// Lines of the documents' `sh` blocks that are not mfrl commands, each with why this test does not
/// run it. Matched exactly; an entry that no document holds any more fails the test.
const NOT_MFRL: &[(&str, &str)] = &[
    (
        "cargo run --release --example new_learner -- learners",
        "the example binary (a user's mfrl with one more learner); tests/suite/learners.rs runs it",
    ),
    (
        "cargo run --release --example new_learner -- bench-learners --suite quick --learners expected-sarsa --out out/sarsa",
        "the example binary; tests/suite/learners.rs runs this command through it",
    ),
    (
        "cargo run --release --example new_learner -- sweep --config configs/sweep-small.toml --learner expected-sarsa --out out/sarsa-sweep",
        "the example binary (about 1 min on 2 cores); tests/suite/learners.rs runs this command through \
         it on one shard of the nine (--shard 1/9)",
    ),
    (
        "cargo test --release",
        "the test suite itself, of which this test is a part (.ci/run runs it)",
    ),
    (
        "pip install ./python",
        "builds and installs the Python package (maturin, about 8 min); .ci/run does it in a fresh \
         virtual environment",
    ),
    (
        "python -m pytest python/tests",
        "the Python package's tests, which need it installed; .ci/run runs them after the cargo \
         tests",
    ),
    (
        "cargo build --release",
        "builds the binary; cargo builds the same binary for this test (CARGO_BIN_EXE_mfrl)",
    ),
    (
        "scripts/sweep-slurm.sh --submit configs/sweep-theorem2.toml out/theorem2 16",
        "needs a Slurm cluster (sbatch) and runs the published sweep (hours); tests/suite/sweep.rs runs \
         this script as two array tasks and checks the merged report against the unsharded one",
    ),
    (
        "parallel target/release/mfrl sweep --config configs/sweep-theorem2.toml --out out/theorem2/shards/{} --shard {}/4 ::: 1 2 3 4 && target/release/mfrl merge out/theorem2/shards/* --out out/theorem2",
        "needs GNU parallel and runs the published sweep (648 points, hours); tests/suite/sweep.rs checks \
         that shards merged equal the unsharded sweep; the flags of its two mfrl commands are \
         checked here against --help",
    ),
];

/// The slowest a command run here may be before the test asks for it to move to the script.
const MAX_RUN: Duration = Duration::from_secs(60);

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// A command found in a document.
#[derive(Debug, Clone)]
struct DocCommand {
    /// `file:line`
    at: String,
    /// the arguments after the binary, as written
    args: Vec<String>,
    /// the exit code the document says it has (0 unless its comment says `exits 3`)
    code: i32,
    /// the comment beside it (sh blocks)
    comment: String,
}

/// One line of an `sh` block: its line number, the command and its comment.
struct ShLine {
    line: usize,
    text: String,
    comment: String,
}

/// The lines of every ```` ```sh ```` block, continuations joined, comments split off.
fn sh_lines(doc: &str) -> Vec<ShLine> {
    let mut out = Vec::new();
    let mut inside = false;
    let mut pending: Option<(usize, String)> = None;
    for (i, raw) in doc.lines().enumerate() {
        let t = raw.trim();
        if !inside {
            inside = t == "```sh";
            continue;
        }
        if t == "```" {
            inside = false;
            continue;
        }
        let (start, mut acc) = pending.take().unwrap_or((i + 1, String::new()));
        if let Some(head) = t.strip_suffix('\\') {
            acc.push_str(head);
            acc.push(' ');
            pending = Some((start, acc));
            continue;
        }
        acc.push_str(t);
        // a comment starts at a `#` that begins a word
        let cut = acc
            .char_indices()
            .find(|&(k, c)| c == '#' && (k == 0 || acc[..k].ends_with(char::is_whitespace)))
            .map(|(k, _)| k);
        let (text, comment) = match cut {
            Some(k) => (&acc[..k], acc[k + 1..].trim().to_string()),
            None => (&acc[..], String::new()),
        };
        let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
        if !text.is_empty() {
            out.push(ShLine {
                line: start,
                text,
                comment,
            });
        }
    }
    assert!(!inside, "an sh block is not closed");
    out
}

/// The inline code spans outside fenced blocks, with the line each starts on; a span may run over
/// a line break (read as a space).
fn inline_spans(doc: &str) -> Vec<(usize, String)> {
    let mut text = String::new();
    let mut fenced = false;
    for line in doc.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced {
            text.push_str(line);
        }
        text.push('\n');
    }
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] != b'`' {
            i += 1;
            continue;
        }
        let run = b[i..].iter().take_while(|&&c| c == b'`').count();
        let open = i;
        let mut j = i + run;
        let mut close = None;
        while j < b.len() {
            if b[j] == b'`' {
                let r = b[j..].iter().take_while(|&&c| c == b'`').count();
                if r == run {
                    close = Some(j);
                    break;
                }
                j += r;
            } else {
                j += 1;
            }
        }
        match close {
            Some(c) => {
                let line = text[..open].matches('\n').count() + 1;
                let span = text[open + run..c].split_whitespace().collect::<Vec<_>>();
                out.push((line, span.join(" ")));
                i = c + run;
            }
            None => i += run,
        }
    }
    out
}

/// The flags (`--name`) a piece of text shows.
fn flags_in(text: &str) -> BTreeSet<String> {
    let b = text.as_bytes();
    let mut out = BTreeSet::new();
    let mut i = 0;
    while i + 2 < b.len() {
        let starts_word = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'-');
        if starts_word && b[i] == b'-' && b[i + 1] == b'-' && b[i + 2].is_ascii_lowercase() {
            let len = b[i + 2..]
                .iter()
                .take_while(|c| c.is_ascii_alphanumeric() || **c == b'-')
                .count();
            out.insert(text[i..i + 2 + len].to_string());
            i += 2 + len;
        } else {
            i += 1;
        }
    }
    out
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_mfrl")
}

/// `mfrl SUBCOMMAND --help`.
fn help(sub: &str) -> String {
    let out = Command::new(bin()).args([sub, "--help"]).output().unwrap();
    assert!(out.status.success(), "mfrl {sub} --help failed");
    String::from_utf8(out.stdout).unwrap()
}

/// The subcommands `mfrl --help` lists (without `help`).
fn subcommands() -> BTreeSet<String> {
    let out = Command::new(bin()).arg("--help").output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let list = text
        .split("Commands:")
        .nth(1)
        .expect("mfrl --help lists its commands");
    list.lines()
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|&n| n != "help")
        .map(str::to_string)
        .collect()
}

/// Every flag of `text` is in `mfrl SUB --help`; the missing ones otherwise.
fn missing_flags(sub: &str, text: &str) -> Vec<String> {
    let h = help(sub);
    let known = flags_in(&h);
    flags_in(text)
        .into_iter()
        .filter(|f| !known.contains(f))
        .collect()
}

/// The arguments with every `--out` value written as `DIR`: how a document's command and the
/// script's line are compared.
fn normalised(args: &[String]) -> Vec<String> {
    let mut out = args.to_vec();
    for k in 1..out.len() {
        if out[k - 1] == "--out" {
            out[k] = "DIR".into();
        }
    }
    out
}

/// An mfrl command's arguments, if `text` is one.
fn mfrl_args(text: &str) -> Option<Vec<String>> {
    let rest = ["cargo run --release --", "target/release/mfrl", "mfrl"]
        .iter()
        .find_map(|p| text.strip_prefix(p).filter(|r| r.starts_with(' ')))?;
    Some(rest.split_whitespace().map(str::to_string).collect())
}

fn expected_code(comment: &str) -> i32 {
    if comment.contains("exits 3") {
        3
    } else {
        0
    }
}

/// The commands of one document's `sh` blocks; its non-mfrl lines are checked against
/// [`NOT_MFRL`] and recorded in `allowed`.
fn sh_commands(file: &str, doc: &str, allowed: &mut BTreeSet<&'static str>) -> Vec<DocCommand> {
    let mut out = Vec::new();
    for l in sh_lines(doc) {
        match mfrl_args(&l.text) {
            Some(args) => out.push(DocCommand {
                at: format!("{file}:{}", l.line),
                args,
                code: expected_code(&l.comment),
                comment: l.comment,
            }),
            None => {
                let entry = NOT_MFRL
                    .iter()
                    .find(|(line, _)| *line == l.text)
                    .unwrap_or_else(|| {
                        panic!(
                            "{file}:{}: `{}` is neither an mfrl command nor in NOT_MFRL (with why it is not run)",
                            l.line, l.text
                        )
                    });
                allowed.insert(entry.0);
            }
        }
    }
    out
}

/// The slow commands of scripts/doc-commands.sh, normalised, each checked for its measured time.
fn slow_commands() -> Vec<(usize, Vec<String>)> {
    let script = read("scripts/doc-commands.sh");
    let lines: Vec<&str> = script.lines().collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let Some(rest) = l.strip_prefix("mfrl ") else {
            continue;
        };
        let above = if i > 0 { lines[i - 1] } else { "" };
        let time = above.strip_prefix("# measured ").unwrap_or_else(|| {
            panic!(
                "scripts/doc-commands.sh:{}: the line above `{l}` must give its time (`# measured …`)",
                i + 1
            )
        });
        let mut t = time.split_whitespace();
        let ok = matches!(
            (t.next().map(|n| n.parse::<f64>().is_ok()), t.next()),
            (Some(true), Some("s" | "min" | "h"))
        );
        assert!(
            ok,
            "scripts/doc-commands.sh:{}: `{above}` does not start with a time (`N s`, `N min`, `N h`)",
            i
        );
        let args: Vec<String> = rest
            .split_whitespace()
            .map(|w| w.trim_matches('"').to_string())
            .collect();
        out.push((i + 1, normalised(&args)));
    }
    assert!(!out.is_empty(), "scripts/doc-commands.sh lists no command");
    out
}

static RUNS: AtomicUsize = AtomicUsize::new(0);

/// Runs one documented command with the substitutions of the module docs and checks its exit code
/// and, with `--json`, its stdout.
fn run(c: &DocCommand) {
    let mut dirs: Vec<PathBuf> = Vec::new();
    let mut args = c.args.clone();
    for k in 1..args.len() {
        if args[k - 1] == "--out" {
            let d = std::env::temp_dir().join(format!(
                "mfrl-docs-{}-{}",
                std::process::id(),
                RUNS.fetch_add(1, Ordering::Relaxed)
            ));
            let _ = std::fs::remove_dir_all(&d);
            args[k] = d.to_str().unwrap().to_string();
            dirs.push(d);
        }
    }
    let shown = format!("{}: `mfrl {}`", c.at, c.args.join(" "));
    // stdout and stderr go to files, so that the child never blocks on a full pipe while it is
    // timed; past MAX_RUN it is killed
    let io = std::env::temp_dir().join(format!(
        "mfrl-docs-{}-{}.io",
        std::process::id(),
        RUNS.fetch_add(1, Ordering::Relaxed)
    ));
    let (so, se) = (io.with_extension("out"), io.with_extension("err"));
    let start = Instant::now();
    let mut child = Command::new(bin())
        .args(&args)
        .current_dir(root())
        .stdout(std::fs::File::create(&so).unwrap())
        .stderr(std::fs::File::create(&se).unwrap())
        .spawn()
        .unwrap();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > MAX_RUN {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "{shown} ran past {MAX_RUN:?}: list it in scripts/doc-commands.sh with its time"
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let took = start.elapsed();
    let (stdout, stderr) = (std::fs::read(&so).unwrap(), std::fs::read(&se).unwrap());
    eprintln!(
        "{:>7.2} s  {}: mfrl {}",
        took.as_secs_f64(),
        c.at,
        c.args.join(" ")
    );
    assert_eq!(
        status.code(),
        Some(c.code),
        "{shown} exits {:?}, the document shows exit {}; stderr:\n{}",
        status.code(),
        c.code,
        String::from_utf8_lossy(&stderr)
    );
    if c.args.iter().any(|a| a == "--json") {
        let v: Value = serde_json::from_slice(&stdout)
            .unwrap_or_else(|e| panic!("{shown}: stdout is not one JSON object: {e}"));
        assert!(v.is_object(), "{shown}: stdout is JSON but not an object");
    }
    for f in dirs.iter().chain([&so, &se]) {
        let _ = std::fs::remove_dir_all(f);
        let _ = std::fs::remove_file(f);
    }
}

/// The proofs' files, sorted.
fn proofs() -> Vec<(String, String)> {
    let mut files: Vec<_> = std::fs::read_dir(root().join("proofs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let name = format!("proofs/{}", p.file_name().unwrap().to_str().unwrap());
            (name, std::fs::read_to_string(&p).unwrap())
        })
        .collect()
}

/// Every command of proofs/*.md, with the subcommand names its prose mentions.
fn proofs_commands(
    allowed: &mut BTreeSet<&'static str>,
) -> (Vec<DocCommand>, Vec<(String, String)>) {
    let subs = subcommands();
    let mut cmds = Vec::new();
    let mut names = Vec::new();
    for (file, doc) in proofs() {
        cmds.extend(sh_commands(&file, &doc, allowed));
        for (line, span) in inline_spans(&doc) {
            let words: Vec<&str> = span.split_whitespace().collect();
            let has_flag = words.iter().any(|w| w.starts_with("--"));
            let at = format!("{file}:{line}");
            match words.first() {
                Some(&"mfrl") if has_flag => cmds.push(DocCommand {
                    at,
                    args: words[1..].iter().map(|w| w.to_string()).collect(),
                    code: 0,
                    comment: String::new(),
                }),
                Some(&"mfrl") => names.push((at, words.get(1).unwrap_or(&"").to_string())),
                Some(w) if has_flag && subs.contains(*w) => {
                    panic!("{at}: `{span}` is a command without its `mfrl`: write it whole")
                }
                Some(w) if w.starts_with("--") => assert!(
                    words.iter().filter(|w| w.starts_with("--")).count() < 2,
                    "{at}: `{span}` is part of a command: write the whole `mfrl …` command"
                ),
                _ => {}
            }
        }
    }
    (cmds, names)
}

#[test]
fn readme_sh_commands_run_as_shown() {
    let cmds = sh_commands("README.md", &read("README.md"), &mut BTreeSet::new());
    assert!(cmds.len() >= 5, "the README's sh blocks hold its commands");
    let slow: Vec<_> = slow_commands().into_iter().map(|(_, a)| a).collect();
    for c in &cmds {
        if slow.contains(&normalised(&c.args)) {
            // too slow for the suite: the README says so beside it, and its flags exist
            assert!(
                c.comment.contains("scripts/doc-commands.sh")
                    && c.comment.chars().any(|ch| ch.is_ascii_digit()),
                "{}: a command run by scripts/doc-commands.sh says so in its comment, with its time",
                c.at
            );
            let missing = missing_flags(&c.args[0], &c.args.join(" "));
            assert!(missing.is_empty(), "{}: no such flags {missing:?}", c.at);
        } else {
            run(c);
        }
    }
}

/// scripts/doc-commands.sh holds only documented commands (of the README's `sh` blocks or of
/// proofs/*.md), each below its measured time; checked before anything runs.
#[test]
fn slow_script_lists_documented_commands_with_times() {
    let mut all = sh_commands("README.md", &read("README.md"), &mut BTreeSet::new());
    all.extend(proofs_commands(&mut BTreeSet::new()).0);
    let documented: Vec<_> = all.iter().map(|c| normalised(&c.args)).collect();
    for (line, s) in slow_commands() {
        assert!(
            documented.contains(&s),
            "scripts/doc-commands.sh:{line}: `mfrl {}` is not a documented command",
            s.join(" ")
        );
    }
}

/// Every line of NOT_MFRL is still shown by a document (so the list cannot hide a stale entry), and
/// the mfrl commands inside those lines (the `parallel` one) have only flags that exist.
#[test]
fn non_mfrl_lines_are_current() {
    let mut allowed = BTreeSet::new();
    sh_commands("README.md", &read("README.md"), &mut allowed);
    for (file, doc) in proofs() {
        sh_commands(&file, &doc, &mut allowed);
    }
    for (line, why) in NOT_MFRL {
        assert!(!why.is_empty());
        assert!(
            allowed.contains(line),
            "NOT_MFRL holds `{line}`, which no document shows any more"
        );
        for part in line.split("&&") {
            let part = part.trim().trim_start_matches("parallel ").trim();
            if let Some(args) = mfrl_args(part) {
                let missing = missing_flags(&args[0], part);
                assert!(missing.is_empty(), "`{part}`: no such flags {missing:?}");
            }
        }
    }
}

/// proofs/*.md's commands: each runs as shown, or is in scripts/doc-commands.sh with its time.
// About 14 s alone, 18–23 s beside the other tests: it runs every documented command of
// proofs/ that takes under about 10 s, as many at once as there are cores.
#[test]
fn proofs_commands_run_or_are_in_the_slow_script() {
    let mut allowed = BTreeSet::new();
    let (cmds, names) = proofs_commands(&mut allowed);
    assert!(
        cmds.len() >= 20,
        "proofs/ gives its reproductions as commands"
    );
    let subs = subcommands();
    for (at, name) in &names {
        assert!(subs.contains(name), "{at}: `mfrl {name}` is no subcommand");
    }
    // first what is not run: the script's commands, whose flags must exist
    let slow: Vec<_> = slow_commands().into_iter().map(|(_, a)| a).collect();
    let mut to_run = Vec::new();
    for c in &cmds {
        assert!(
            subs.contains(&c.args[0]),
            "{}: no subcommand `{}`",
            c.at,
            c.args[0]
        );
        if slow.contains(&normalised(&c.args)) {
            let missing = missing_flags(&c.args[0], &c.args.join(" "));
            assert!(missing.is_empty(), "{}: no such flags {missing:?}", c.at);
        } else {
            to_run.push(c);
        }
    }
    let ran = to_run.len();
    // independent commands (each its own temporary folders), so as many at once as there are cores
    let next = AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                while let Some(c) = to_run.get(next.fetch_add(1, Ordering::Relaxed)) {
                    run(c);
                }
            });
        }
    });
    eprintln!(
        "{ran} proofs commands run, {} in scripts/doc-commands.sh",
        slow.len()
    );
}

#[test]
fn readme_command_table_matches_the_cli() {
    let readme = read("README.md");
    let subs = subcommands();
    let mut rows = BTreeSet::new();
    for (i, line) in readme.lines().enumerate() {
        let Some(rest) = line.strip_prefix("| `mfrl ") else {
            continue;
        };
        let sub = rest.split([' ', '`']).next().unwrap().to_string();
        assert!(
            subs.contains(&sub),
            "README.md:{}: `mfrl {sub}` is no subcommand",
            i + 1
        );
        let missing = missing_flags(&sub, line);
        assert!(
            missing.is_empty(),
            "README.md:{}: the table shows flags that `mfrl {sub} --help` does not have: {missing:?}",
            i + 1
        );
        rows.insert(sub);
    }
    let absent: Vec<_> = subs.difference(&rows).collect();
    assert!(
        absent.is_empty(),
        "subcommands without a row in the README's table: {absent:?}"
    );
}

/// The extraction itself: a line with a comment and a continuation, a span over a line break, a
/// flag list, and the substitution rule's normal form.
#[test]
fn extraction_reads_what_a_reader_reads() {
    let doc = "x\n```sh\nmfrl a --b 1   # exits 3: why\nmfrl c \\\n  --d 2\n```\n`mfrl e\n--f DIR` and ``g`h``\n";
    let l = sh_lines(doc);
    assert_eq!(l.len(), 2);
    assert_eq!((l[0].line, l[0].text.as_str()), (3, "mfrl a --b 1"));
    assert_eq!(expected_code(&l[0].comment), 3);
    assert_eq!((l[1].line, l[1].text.as_str()), (4, "mfrl c --d 2"));
    assert_eq!(expected_code(&l[1].comment), 0);
    let s = inline_spans(doc);
    assert_eq!(
        s,
        vec![(7, "mfrl e --f DIR".to_string()), (8, "g`h".to_string())]
    );
    let f: Vec<_> = flags_in("[--dt X] a--b `--x-y`|--z2").into_iter().collect();
    assert_eq!(f, ["--dt", "--x-y", "--z2"]);
    let args: Vec<String> = ["ddpg", "--out", "/tmp/x", "--json"]
        .map(String::from)
        .to_vec();
    assert_eq!(normalised(&args), ["ddpg", "--out", "DIR", "--json"]);
    assert_eq!(mfrl_args("mfrlx a"), None);
    assert_eq!(
        mfrl_args("cargo run --release -- solve --grid 4"),
        Some(vec!["solve".into(), "--grid".into(), "4".into()])
    );
}

//! The one resumable journal of every runner that writes rows to a folder (`mfrl sweep`,
//! `mfrl bench-learners`, `mfrl population --out`).
//!
//! A folder holds `journal.json` — every setting that changes a result (the learner and its
//! settings, the reference, the sample and evaluation settings, the model files' contents by
//! hash, the crate version), and the axes of the run's points — beside the rows file, one JSON
//! object a line, appended and flushed as each row finishes. A row's key is its point's
//! coordinates; with the settings of `journal.json` (whose hash every row carries as
//! `settings_hash`) that names all of its inputs.
//!
//! A rerun into a folder resumes only what was computed with the same settings:
//! * the same settings: finished rows are kept, the rest is run;
//! * the same settings with other values on an axis (a new n, a new seed, …): the run goes on,
//!   adding the new points and reusing the rows it shares (`journal.json` records the union of the
//!   axes' values);
//! * any other difference (a setting): refused, naming the first differing field, before anything
//!   is written;
//! * rows but no `journal.json` (a folder written before the journal existed): refused.
//!
//! A kill can leave a partial last line: it is dropped (and recomputed); a malformed line elsewhere
//! is an error.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

use crate::error::{Error, Result};

/// The file that records a folder's settings.
pub const JOURNAL_FILE: &str = "journal.json";

/// A 64-bit FNV-1a hash, hex (the model files' contents, the settings).
pub fn hash_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The hash of a file's contents.
pub fn file_hash(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io("read", path, e))?;
    Ok(hash_hex(&bytes))
}

/// A fingerprint of a finite model as it computes: the bits of γ, Δt, its sizes, its noise law,
/// and of its reward and step at three fixed distributions (the barycentre, a vertex, an interior
/// point) for every feedback (the first 256) and every noise outcome. Two models with the same
/// fingerprint agree there to the bit; any parameter that changes a result changes it.
pub fn fingerprint<M: crate::model::MeanFieldModel + ?Sized>(model: &M) -> String {
    let d = model.n_states();
    let nj = model.n_feedbacks();
    let mut bits: Vec<u8> = Vec::new();
    let mut put = |x: f64| bits.extend_from_slice(&x.to_bits().to_le_bytes());
    put(model.gamma());
    put(model.dt());
    put(d as f64);
    put(nj as f64);
    for &p in model.noise_probs() {
        put(p);
    }
    let bary = vec![1.0 / d as f64; d];
    let mut vertex = vec![0.0; d];
    vertex[0] = 1.0;
    let w: f64 = (1..=d).map(|i| i as f64).sum();
    let interior: Vec<f64> = (1..=d).map(|i| i as f64 / w).collect();
    let mut out = vec![0.0; d];
    for mu in [&bary, &vertex, &interior] {
        for j in 0..nj.min(256) {
            put(model.reward(mu, j));
            for e in 0..model.noise_probs().len() {
                model.step(mu, j, e, &mut out);
                for &x in &out {
                    put(x);
                }
            }
        }
    }
    hash_hex(&bits)
}

/// The settings hash of a journal: of its `settings` (axes excluded), canonical JSON.
fn settings_hash(settings: &Value) -> String {
    hash_hex(
        serde_json::to_string(settings)
            .expect("JSON values serialise")
            .as_bytes(),
    )
}

/// What a folder records.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
struct Record {
    /// Which runner wrote it.
    kind: String,
    /// The crate version that computed the rows.
    crate_version: String,
    /// Every setting that changes a result.
    settings: Value,
    /// The axes of the points (name → list of values); a rerun may add values.
    axes: serde_json::Map<String, Value>,
    /// The hash of `settings`.
    settings_hash: String,
}

/// An open journal: the rows file, appended to under a lock.
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
    hash: String,
}

/// The first field at which two JSON values differ, as a dotted path, with both values.
fn first_difference(path: &str, old: &Value, new: &Value) -> Option<(String, String, String)> {
    match (old, new) {
        (Value::Object(a), Value::Object(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match (a.get(k), b.get(k)) {
                    (Some(x), Some(y)) => {
                        if let Some(d) = first_difference(&p, x, y) {
                            return Some(d);
                        }
                    }
                    (x, y) => {
                        return Some((p, show(x), show(y)));
                    }
                }
            }
            None
        }
        _ if old == new => None,
        _ => Some((path.to_string(), old.to_string(), new.to_string())),
    }
}

fn show(v: Option<&Value>) -> String {
    v.map_or("absent".into(), |v| v.to_string())
}

impl Journal {
    /// Opens the journal of `dir` for a run of `kind` with `settings` (every input that changes a
    /// result) and `axes` (name → the list of its values), and reads the finished rows of
    /// `rows_file`. Refuses (an `Error` naming the first differing field) a folder written with
    /// other settings, or whose axes had values this run lacks; creates the folder, the journal and
    /// the rows file otherwise. Returns the journal and the rows already there.
    pub fn open<R: DeserializeOwned + Serialize>(
        dir: &Path,
        rows_file: &str,
        kind: &str,
        settings: Value,
        axes: serde_json::Map<String, Value>,
    ) -> Result<(Journal, Vec<R>)> {
        let mut rec = Self::check_record(dir, rows_file, kind, settings, axes)?;
        let jpath = dir.join(JOURNAL_FILE);
        let path = dir.join(rows_file);
        // record the union of the axes' values seen in this folder
        if let Ok(text) = std::fs::read_to_string(&jpath) {
            if let Ok(old) = serde_json::from_str::<Record>(&text) {
                for (k, v) in old.axes {
                    if let (Some(Value::Array(now)), Value::Array(was)) = (rec.axes.get_mut(&k), v)
                    {
                        for x in was {
                            if !now.contains(&x) {
                                now.push(x);
                            }
                        }
                    }
                }
            }
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io("write", dir, e))?;
        let rows = read_rows::<R>(&path)?;
        // rewrite without a truncated last line, so that appends start on a fresh line
        let clean: String = rows
            .iter()
            .map(|r| serde_json::to_string(r).expect("rows serialise") + "\n")
            .collect();
        std::fs::write(&path, clean).map_err(|e| Error::io("write", &path, e))?;
        let text = serde_json::to_string_pretty(&rec).expect("journals serialise");
        std::fs::write(&jpath, text + "\n").map_err(|e| Error::io("write", &jpath, e))?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|e| Error::io("write", &path, e))?;
        Ok((
            Journal {
                path,
                file: Mutex::new(file),
                hash: rec.settings_hash,
            },
            rows,
        ))
    }

    /// Checks that `dir` may be resumed by a run of `kind` with `settings` and `axes` (see
    /// [`Journal::open`]), writing nothing: what a CLI calls before it writes anything there.
    pub fn check(
        dir: &Path,
        rows_file: &str,
        kind: &str,
        settings: &Value,
        axes: &serde_json::Map<String, Value>,
    ) -> Result<()> {
        Self::check_record(dir, rows_file, kind, settings.clone(), axes.clone()).map(|_| ())
    }

    fn check_record(
        dir: &Path,
        rows_file: &str,
        kind: &str,
        settings: Value,
        axes: serde_json::Map<String, Value>,
    ) -> Result<Record> {
        let rec = Record {
            kind: kind.into(),
            crate_version: env!("CARGO_PKG_VERSION").into(),
            settings_hash: settings_hash(&settings),
            settings,
            axes,
        };
        let jpath = dir.join(JOURNAL_FILE);
        let path = dir.join(rows_file);
        if jpath.exists() {
            let text = std::fs::read_to_string(&jpath).map_err(|e| Error::io("read", &jpath, e))?;
            let old: Record = serde_json::from_str(&text).map_err(|e| Error::Config {
                path: jpath.display().to_string(),
                message: format!("not a journal of this crate: {e}"),
            })?;
            Self::compatible(dir, &old, &rec)?;
        } else if path.exists() && std::fs::metadata(&path).is_ok_and(|m| m.len() > 0) {
            return Err(Error::range(
                "out",
                dir.display(),
                format!(
                    "a new folder, or one written with the same settings: it has {rows_file} but no {JOURNAL_FILE} \
                     (written before the journal existed), so what its rows were computed with is unknown"
                ),
            ));
        }
        Ok(rec)
    }

    /// Whether a folder recorded as `old` may be resumed by `new`.
    fn compatible(dir: &Path, old: &Record, new: &Record) -> Result<()> {
        let refuse = |field: &str, was: &str, now: &str| {
            Error::range(
                "out",
                dir.display(),
                format!(
                    "a folder written with the same settings: {} records `{field}` = {was}, this run has {now} \
                     (use another --out, or the same settings)",
                    JOURNAL_FILE
                ),
            )
        };
        if old.kind != new.kind {
            return Err(refuse("kind", &old.kind, &new.kind));
        }
        if old.crate_version != new.crate_version {
            return Err(refuse(
                "crate_version",
                &old.crate_version,
                &new.crate_version,
            ));
        }
        if let Some((f, a, b)) = first_difference("settings", &old.settings, &new.settings) {
            return Err(refuse(&f, &a, &b));
        }
        // the same axes (their values may differ: the points are keyed by them)
        let names = |r: &Record| r.axes.keys().cloned().collect::<Vec<_>>().join(", ");
        if names(old) != names(new) {
            return Err(refuse("axes", &names(old), &names(new)));
        }
        Ok(())
    }

    /// The hash of the settings (every row carries it as `settings_hash`).
    pub fn settings_hash(&self) -> &str {
        &self.hash
    }

    /// Appends one row (a line, flushed).
    pub fn append<R: Serialize>(&self, row: &R) -> Result<()> {
        let line = serde_json::to_string(row).expect("rows serialise");
        let mut f = self.file.lock().expect("no panics while held");
        writeln!(f, "{line}")
            .and_then(|_| f.flush())
            .map_err(|e| Error::io("write", &self.path, e))
    }
}

/// Joins the journals of `dirs` (shards of one run) into `out`'s: every one must record the same
/// kind, crate version and settings (an error naming the first folder that differs); the axes are
/// the union of theirs.
pub fn merge_journals(dirs: &[PathBuf], out: &Path) -> Result<()> {
    let mut merged: Option<Record> = None;
    for d in dirs {
        let jpath = d.join(JOURNAL_FILE);
        let text = std::fs::read_to_string(&jpath).map_err(|e| Error::io("read", &jpath, e))?;
        let rec: Record = serde_json::from_str(&text).map_err(|e| Error::Config {
            path: jpath.display().to_string(),
            message: format!("not a journal of this crate: {e}"),
        })?;
        match &mut merged {
            None => merged = Some(rec),
            Some(m) => {
                if (&m.kind, &m.crate_version, &m.settings_hash)
                    != (&rec.kind, &rec.crate_version, &rec.settings_hash)
                {
                    let field = first_difference("settings", &m.settings, &rec.settings)
                        .map_or("kind or crate_version".into(), |d| d.0);
                    return Err(Error::range(
                        "merge",
                        d.display(),
                        format!("shards of one run: its {JOURNAL_FILE} differs from the first folder's at `{field}`"),
                    ));
                }
                for (k, v) in rec.axes {
                    let e = m.axes.entry(k).or_insert(Value::Array(vec![]));
                    if let (Value::Array(a), Value::Array(b)) = (e, v) {
                        for x in b {
                            if !a.contains(&x) {
                                a.push(x);
                            }
                        }
                    }
                }
            }
        }
    }
    if let Some(m) = merged {
        std::fs::create_dir_all(out).map_err(|e| Error::io("write", out, e))?;
        let jpath = out.join(JOURNAL_FILE);
        let text = serde_json::to_string_pretty(&m).expect("journals serialise");
        std::fs::write(&jpath, text + "\n").map_err(|e| Error::io("write", &jpath, e))?;
    }
    Ok(())
}

/// Reads the rows of a JSONL file (none when it does not exist): a truncated last line from a
/// kill is dropped, a malformed line elsewhere is an error.
pub fn read_rows<R: DeserializeOwned>(path: &Path) -> Result<Vec<R>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::io("read", path, e))?;
    let complete = text.ends_with('\n');
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let mut out = Vec::with_capacity(lines.len());
    for (k, l) in lines.iter().enumerate() {
        match serde_json::from_str::<R>(l) {
            Ok(r) => out.push(r),
            Err(_) if k + 1 == lines.len() && !complete => {}
            Err(e) => {
                return Err(Error::Config {
                    path: path.display().to_string(),
                    message: format!("line {}: {e}", k + 1),
                })
            }
        }
    }
    Ok(out)
}

/// A JSON object of axes from (name, values) pairs.
pub fn axes<const N: usize>(pairs: [(&str, Value); N]) -> serde_json::Map<String, Value> {
    pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn open(dir: &Path, s: Value, n: Value) -> Result<Vec<Value>> {
        Journal::open::<Value>(dir, "rows.jsonl", "test", s, axes([("n", n)])).map(|(j, r)| {
            j.append(&json!({"n": 1})).unwrap();
            r
        })
    }

    #[test]
    fn resumes_same_settings_adds_points_refuses_others() {
        let d = std::env::temp_dir().join(format!("mfrl-journal-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        assert!(open(&d, json!({"learner": "mfq"}), json!([1, 2]))
            .unwrap()
            .is_empty());
        assert_eq!(
            open(&d, json!({"learner": "mfq"}), json!([1, 2]))
                .unwrap()
                .len(),
            1
        );
        // a new value on an axis resumes
        assert_eq!(
            open(&d, json!({"learner": "mfq"}), json!([1, 2, 3]))
                .unwrap()
                .len(),
            2
        );
        // another learner is refused, naming the field
        let e = open(&d, json!({"learner": "mfq-interpolated"}), json!([1, 2, 3]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("settings.learner"), "{e}");
        // a subset of an axis resumes too (its rows are the same computations)
        assert_eq!(
            open(&d, json!({"learner": "mfq"}), json!([1, 3]))
                .unwrap()
                .len(),
            3
        );
        // a truncated last line is dropped
        let p = d.join("rows.jsonl");
        let mut t = std::fs::read_to_string(&p).unwrap();
        t.push_str("{\"n\": ");
        std::fs::write(&p, t).unwrap();
        assert_eq!(
            open(&d, json!({"learner": "mfq"}), json!([1, 2, 3]))
                .unwrap()
                .len(),
            4
        );
        let rec: Record =
            serde_json::from_str(&std::fs::read_to_string(d.join(JOURNAL_FILE)).unwrap()).unwrap();
        assert_eq!(rec.axes["n"], json!([1, 2, 3]));
        let _ = std::fs::remove_dir_all(&d);
    }
}

//! The fuzz tests' shared parts (docs/reliability.md, "Fuzzing"): the number of cases, a scratch
//! folder per test thread, and the structure-aware mutations of a text file (values replaced,
//! lines deleted or duplicated, snippets inserted, the text cut, bytes changed).

use std::path::PathBuf;

use proptest::prelude::*;

/// The number of cases: `COOP_FUZZ_CASES` when set (a long run), else `default`.
pub fn cases(default: u32) -> u32 {
    std::env::var("COOP_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// This thread's scratch folder `coop-fuzz-<name>-<pid>-<thread>`, under TMPDIR (so that a long
/// run can put it on /dev/shm), created on first use and removed when the thread ends: libtest runs
/// each test on a thread of its own.
pub fn scratch_dir(name: &'static str) -> PathBuf {
    struct Scratch(Vec<PathBuf>);
    impl Drop for Scratch {
        fn drop(&mut self) {
            for dir in &self.0 {
                let _ = std::fs::remove_dir_all(dir);
            }
        }
    }
    thread_local! {
        static SCRATCH: std::cell::RefCell<Scratch> = const { std::cell::RefCell::new(Scratch(Vec::new())) };
    }
    let dir = std::env::temp_dir().join(format!(
        "coop-fuzz-{name}-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    SCRATCH.with(|s| {
        let mut s = s.borrow_mut();
        if !s.0.contains(&dir) {
            s.0.push(dir.clone());
        }
    });
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// One mutation of a text. Indices are taken modulo the text's values, lines or bytes.
#[derive(Debug, Clone)]
pub enum Edit {
    /// Replace the value at this index (of the ranges the format's `values` finds) by the text.
    Value(usize, &'static str),
    /// Delete a line.
    DeleteLine(usize),
    /// Duplicate a line.
    DuplicateLine(usize),
    /// Insert a snippet.
    Insert(usize, &'static str),
    /// Cut the text at this byte.
    Truncate(usize),
    /// Set this byte.
    Byte(usize, u8),
}

/// Random [`Edit`]s: values from `values`, inserted snippets from `snippets`.
pub fn edit(
    values: &'static [&'static str],
    snippets: &'static [&'static str],
) -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (any::<usize>(), prop::sample::select(values)).prop_map(|(i, v)| Edit::Value(i, v)),
        1 => any::<usize>().prop_map(Edit::DeleteLine),
        1 => any::<usize>().prop_map(Edit::DuplicateLine),
        2 => (any::<usize>(), prop::sample::select(snippets)).prop_map(|(i, s)| Edit::Insert(i, s)),
        1 => any::<usize>().prop_map(Edit::Truncate),
        1 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Byte(i, b)),
    ]
}

/// The byte ranges of the values of TOML `key = value` lines (to the end of the line, comments kept
/// out).
pub fn toml_values(text: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        if let Some(eq) = line.find(" = ") {
            let body = line[eq + 3..].trim_end_matches('\n');
            let end = body.find(" #").unwrap_or(body.len());
            out.push((start + eq + 3, start + eq + 3 + end));
        }
        start += line.len();
    }
    out
}

/// Applies `edits` to a line-structured text (TOML): a snippet is inserted as a line of its own and
/// every line edit leaves the text ending with a newline. `values` finds the value ranges.
pub fn apply_lines(text: &str, edits: &[Edit], values: fn(&str) -> Vec<(usize, usize)>) -> String {
    let mut t = text.to_string();
    for e in edits {
        let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
        match e {
            Edit::Value(i, v) => {
                replace_value(&mut t, *i, v, values);
                continue;
            }
            Edit::DeleteLine(i) if !lines.is_empty() => {
                lines.remove(i % lines.len());
            }
            Edit::DuplicateLine(i) if !lines.is_empty() => {
                let k = i % lines.len();
                lines.insert(k, lines[k].clone());
            }
            Edit::Insert(i, s) => {
                let k = i % (lines.len() + 1);
                lines.insert(k, s.trim_end_matches('\n').to_string());
            }
            Edit::Truncate(i) => {
                let at = char_boundary(&t, i % (t.len() + 1));
                t.truncate(at);
                continue;
            }
            Edit::Byte(i, b) => {
                t = set_byte(t, *i, *b);
                continue;
            }
            _ => {}
        }
        t = lines.join("\n");
        t.push('\n');
    }
    t
}

/// Applies `edits` to a text without line structure (XML): a snippet is inserted at a byte, lines
/// are rejoined without a final newline. `values` finds the value ranges.
pub fn apply_text(text: &str, edits: &[Edit], values: fn(&str) -> Vec<(usize, usize)>) -> String {
    let mut t = text.to_string();
    for e in edits {
        match e {
            Edit::Value(i, v) => replace_value(&mut t, *i, v, values),
            Edit::DeleteLine(i) | Edit::DuplicateLine(i) => {
                let mut lines: Vec<&str> = t.lines().collect();
                if !lines.is_empty() {
                    let k = i % lines.len();
                    if matches!(e, Edit::DeleteLine(_)) {
                        lines.remove(k);
                    } else {
                        lines.insert(k, lines[k]);
                    }
                }
                t = lines.join("\n");
            }
            Edit::Insert(i, s) => {
                let at = char_boundary(&t, i % t.len().max(1));
                t.insert_str(at, s);
            }
            Edit::Truncate(i) => {
                let at = char_boundary(&t, i % t.len().max(1));
                t.truncate(at);
            }
            Edit::Byte(i, b) => t = set_byte(t, *i, *b),
        }
    }
    t
}

/// [`Edit::Value`]: the value range `i` (modulo their number) of those `values` finds replaced by `v`.
fn replace_value(t: &mut String, i: usize, v: &str, values: fn(&str) -> Vec<(usize, usize)>) {
    let vs = values(t);
    if !vs.is_empty() {
        let (a, b) = vs[i % vs.len()];
        t.replace_range(a..b, v);
    }
}

/// The largest char boundary of `t` at or before `i`.
fn char_boundary(t: &str, mut i: usize) -> usize {
    i = i.min(t.len());
    while !t.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// [`Edit::Byte`]: byte `i` (modulo the length) set to `b`, invalid UTF-8 then replaced by U+FFFD.
fn set_byte(t: String, i: usize, b: u8) -> String {
    let mut bytes = t.into_bytes();
    if !bytes.is_empty() {
        let k = i % bytes.len();
        bytes[k] = b;
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_edits_keep_the_structure_they_promise() {
        let text = "a = 1 # one\nb = \"x\"\n";
        assert_eq!(toml_values(text), vec![(4, 5), (16, 19)]);
        assert_eq!(
            apply_lines(text, &[Edit::Value(0, "nan")], toml_values),
            "a = nan # one\nb = \"x\"\n"
        );
        assert_eq!(
            apply_lines(text, &[Edit::Insert(1, "[c]\n")], toml_values),
            "a = 1 # one\n[c]\nb = \"x\"\n"
        );
        assert_eq!(
            apply_lines(text, &[Edit::DeleteLine(3)], toml_values),
            "a = 1 # one\n"
        );
        assert_eq!(apply_lines(text, &[Edit::Truncate(3)], toml_values), "a =");
        assert_eq!(
            apply_text("<a x=\"1\"/>", &[Edit::Insert(2, "!")], |_| Vec::new()),
            "<a! x=\"1\"/>"
        );
        assert_eq!(
            apply_text("é", &[Edit::Truncate(1)], |_| Vec::new()),
            "",
            "a cut inside a character moves back to its start"
        );
    }

    #[test]
    fn the_scratch_folder_is_per_thread_and_exists() {
        let a = scratch_dir("testkit");
        assert!(a.is_dir());
        let b = std::thread::spawn(|| scratch_dir("testkit"))
            .join()
            .unwrap();
        assert_ne!(a, b);
        assert!(!b.exists(), "removed when its thread ended");
    }
}

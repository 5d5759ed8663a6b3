//! The house's invariants, enforced on the source tree rather than
//! described: each layer imports only the layers below it, the library
//! prints nothing, and a component kind is told apart only inside
//! `src/machine/components/`. Each check reads every `.rs` file under
//! `src/` with comments (and, where they cannot matter, string contents)
//! blanked, and fails with `file:line`, what was found and why it breaks
//! the rule.

use std::fs;
use std::path::{Path, PathBuf};

/// The layers, lowest first: each may use only those before it.
const LAYERS: [&str; 7] = [
    "machine", "analysis", "study", "present", "paper", "console", "cli",
];

/// One source file: its path from the repository root (with `/`) and text.
struct Source {
    path: String,
    text: String,
}

/// Every `.rs` file under `dir`, sorted by path.
fn sources(dir: &Path) -> Vec<Source> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in fs::read_dir(dir).expect("readable source folder") {
            let path = entry.expect("a folder entry").path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut paths = Vec::new();
    walk(&root.join(dir), &mut paths);
    paths.sort();
    paths
        .into_iter()
        .map(|p| Source {
            path: p
                .strip_prefix(root)
                .expect("under the root")
                .to_string_lossy()
                .replace('\\', "/"),
            text: fs::read_to_string(&p).expect("readable source"),
        })
        .collect()
}

/// The text with every comment blanked, and string and character
/// contents too unless `keep_strings`; newlines are kept, so line numbers
/// stay right, and so do byte offsets (a blanked character becomes as
/// many spaces as it has bytes). Handles nested block comments, raw strings (`r#"…"#`),
/// escapes, character literals and lifetimes.
fn code(text: &str, keep_strings: bool) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |ch: char| -> String {
        if ch == '\n' {
            "\n".into()
        } else {
            " ".repeat(ch.len_utf8())
        }
    };
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut i = 0;
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                out.push_str(&blank(c[i]));
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push_str(&blank(c[i]));
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && (i == 0 || !ident(c[i - 1]) || (c[i - 1] == 'b' && (i < 2 || !ident(c[i - 2]))))
            && matches!(next, Some('"') | Some('#'))
        {
            // A raw string: r, hashes, quote … quote, as many hashes.
            let mut j = i + 1;
            while c.get(j) == Some(&'#') {
                j += 1;
            }
            if c.get(j) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            let hashes = j - i - 1;
            out.extend(&c[i..=j]);
            j += 1;
            while j < c.len() {
                if c[j] == '"' && (1..=hashes).all(|k| c.get(j + k) == Some(&'#')) {
                    break;
                }
                if keep_strings {
                    out.push(c[j]);
                } else {
                    out.push_str(&blank(c[j]));
                }
                j += 1;
            }
            out.extend(&c[j.min(c.len())..(j + 1 + hashes).min(c.len())]);
            i = j + 1 + hashes;
        } else if c[i] == '"' {
            out.push('"');
            i += 1;
            while i < c.len() && c[i] != '"' {
                let n = if c[i] == '\\' { 2 } else { 1 };
                for &ch in &c[i..(i + n).min(c.len())] {
                    if keep_strings {
                        out.push(ch);
                    } else {
                        out.push_str(&blank(ch));
                    }
                }
                i += n;
            }
            out.push('"');
            i += 1;
        } else if c[i] == '\'' {
            // A character literal ('x', '\n', '\''), else a lifetime.
            let end = if next == Some('\\') {
                (i + 2..c.len()).find(|&k| c[k] == '\'')
            } else if c.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match end {
                Some(e) => {
                    out.push('\'');
                    for &ch in &c[i + 1..e] {
                        out.push_str(&blank(ch));
                    }
                    out.push('\'');
                    i = e + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// The 1-based line of a byte offset.
fn line_of(text: &str, at: usize) -> usize {
    text[..at].matches('\n').count() + 1
}

/// The layer a file belongs to (its folder under `src/`; `src/main.rs` is
/// the CLI), `Some("output")` for the leaf, `None` for the crate root.
fn layer_of(path: &str) -> Option<&str> {
    let rest = path.strip_prefix("src/")?;
    match rest {
        "main.rs" => Some("cli"),
        "lib.rs" => None,
        "output.rs" => Some("output"),
        _ => rest.split('/').next(),
    }
}

/// The crate's top-level modules a text names through `crate::`, with the
/// byte offset of each: `crate::a::…` gives `a`, `crate::{a::x, b}` gives
/// `a` and `b`.
fn crate_paths(code: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    let ident = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let mut from = 0;
    while let Some(k) = code[from..].find("crate::") {
        let at = from + k;
        from = at + 7;
        if at > 0 && ident(bytes[at - 1]) {
            continue; // `anacrate::`, not the crate
        }
        let rest = &code[from..];
        let rest = rest.trim_start();
        if let Some(group) = rest.strip_prefix('{') {
            // The first segment of each item at the group's top level.
            let mut depth = 0;
            let mut item_start = true;
            for (j, ch) in group.char_indices() {
                match ch {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => item_start = true,
                    c if item_start && depth == 0 && (c.is_alphanumeric() || c == '_') => {
                        let name: String = group[j..]
                            .chars()
                            .take_while(|c| c.is_alphanumeric() || *c == '_')
                            .collect();
                        out.push((at, name));
                        item_start = false;
                    }
                    _ => {}
                }
            }
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                out.push((at, name));
            }
        }
    }
    out
}

/// Every import of a layer above the importer (or, from the leaf
/// `output.rs`, of anything of the crate): `(file, line, target)`.
fn upward_imports() -> Vec<(String, usize, String)> {
    let rank = |l: &str| LAYERS.iter().position(|&x| x == l);
    let mut found = Vec::new();
    for s in sources(Path::new("src")) {
        let Some(layer) = layer_of(&s.path) else {
            continue;
        };
        let code = code(&s.text, false);
        for (at, target) in crate_paths(&code) {
            let upward = match (layer, rank(layer), rank(&target)) {
                ("output", _, _) => target != "output",
                (_, Some(me), Some(them)) => them > me,
                _ => false,
            };
            if upward {
                found.push((s.path.clone(), line_of(&code, at), target));
            }
        }
    }
    found
}

#[test]
fn no_layer_imports_one_above_it() {
    let found = upward_imports();
    let mut problems = Vec::new();
    for (file, line, target) in &found {
        let layer = layer_of(file).unwrap_or("?");
        let why = if layer == "output" {
            "src/output.rs is a leaf: it may use nothing of the crate".to_string()
        } else {
            format!(
                "layer `{layer}` may use only the layers below it ({})",
                LAYERS.join(" < ")
            )
        };
        problems.push(format!("{file}:{line}: uses `crate::{target}`: {why}"));
    }
    assert!(problems.is_empty(), "\n{}\n", problems.join("\n"));
}

/// The files that may write to the terminal: the binary and the CLI.
fn may_print(path: &str) -> bool {
    path == "src/main.rs" || path.starts_with("src/cli/")
}

#[test]
fn the_library_prints_nothing() {
    const PRINTS: [&str; 5] = ["println!", "print!", "eprintln!", "eprint!", "dbg!"];
    const STREAMS: [&str; 2] = ["stdout", "stderr"];
    let mut problems = Vec::new();
    for s in sources(Path::new("src")) {
        if may_print(&s.path) {
            continue;
        }
        let code = code(&s.text, false);
        let b = code.as_bytes();
        let ident = |i: usize| b[i].is_ascii_alphanumeric() || b[i] == b'_';
        for word in PRINTS.iter().chain(&STREAMS) {
            for (at, _) in code.match_indices(word) {
                let end = at + word.len();
                let whole = (at == 0 || !ident(at - 1)) && (end >= b.len() || !ident(end));
                if whole {
                    problems.push(format!(
                        "{}:{}: `{word}` in the library: only src/main.rs and src/cli/ talk to the terminal; return the text and let the CLI print it",
                        s.path,
                        line_of(&code, at)
                    ));
                }
            }
        }
    }
    assert!(problems.is_empty(), "\n{}\n", problems.join("\n"));
}

/// The component kinds: the variant names of `ComponentSpec` (from the
/// registry in `components/mod.rs`) and the operator's labels (each kind's
/// `fn label`).
fn kinds() -> (Vec<String>, Vec<String>) {
    let folder = sources(Path::new("src/machine/components"));
    let registry = folder
        .iter()
        .find(|s| s.path.ends_with("components/mod.rs"))
        .expect("components/mod.rs");
    let start = registry
        .text
        .find("registry! {")
        .expect("the kind registry");
    let body = &registry.text[start..];
    let body = &body[..body.find("\n}").expect("the registry's end")];
    let variants = body
        .lines()
        .filter_map(|l| l.trim().split_once(" => "))
        .map(|(v, _)| v.trim().to_string())
        .collect();
    let labels = folder
        .iter()
        .filter_map(|s| {
            let at = s.text.find("fn label(&self)")?;
            let after = &s.text[at..];
            let open = after.find('"')? + 1;
            let len = after[open..].find('"')?;
            Some(after[open..open + len].to_string())
        })
        .collect();
    (variants, labels)
}

#[test]
fn component_kinds_are_told_apart_only_in_their_folder() {
    let (variants, labels) = kinds();
    assert!(
        variants.len() >= 12 && labels.len() >= 12,
        "the kind registry or the labels could not be read: {variants:?} {labels:?}"
    );
    let mut problems = Vec::new();
    for s in sources(Path::new("src")) {
        if s.path.starts_with("src/machine/components/") {
            continue;
        }
        let bare = code(&s.text, false);
        for v in &variants {
            let path = format!("ComponentSpec::{v}");
            for (at, _) in bare.match_indices(&path) {
                let end = at + path.len();
                let b = bare.as_bytes();
                if end < b.len() && (b[end].is_ascii_alphanumeric() || b[end] == b'_') {
                    continue;
                }
                problems.push(format!(
                    "{}:{}: `{path}` names a kind outside src/machine/components/: ask the kind (a method of `Kind` or `ComponentSpec`) instead of matching it",
                    s.path,
                    line_of(&bare, at)
                ));
            }
        }
        let quoted = code(&s.text, true);
        for name in labels.iter().chain(&variants) {
            let lit = format!("\"{name}\"");
            for (at, _) in quoted.match_indices(&lit) {
                let before = quoted[..at].trim_end();
                let after = quoted[at + lit.len()..].trim_start();
                // Compared with a kind: on a line that reads one, or as an
                // arm of a `match` on one (other words, such as the
                // console's `pot` command, are not kinds).
                let line_start = quoted[..at].rfind('\n').map_or(0, |k| k + 1);
                let line_end = quoted[at..].find('\n').map_or(quoted.len(), |k| at + k);
                let line = &quoted[line_start..line_end];
                let reads_kind = |t: &str| t.contains("kind") || t.contains("label");
                let compared = (before.ends_with("==")
                    || before.ends_with("!=")
                    || ["==", "!="].iter().any(|op| after.starts_with(op)))
                    && reads_kind(line);
                let arm = ["=>", "|"].iter().any(|op| after.starts_with(op))
                    && bare[..at].rfind("match ").is_some_and(|m| {
                        let scrutinee = &bare[m..at];
                        reads_kind(&scrutinee[..scrutinee.find('{').unwrap_or(0)])
                    });
                if compared || arm {
                    problems.push(format!(
                        "{}:{}: compares with the kind name {lit} outside src/machine/components/: ask the kind instead",
                        s.path,
                        line_of(&quoted, at)
                    ));
                }
            }
        }
    }
    assert!(problems.is_empty(), "\n{}\n", problems.join("\n"));
}

#[test]
fn the_source_reader_blanks_comments_and_strings_but_keeps_lines() {
    let text = "a // crate::x\nb /* c /* d */ e */ \"crate::y\" r#\"q\"# 'z' '\\'' f<'a>\nprintln!";
    let blanked = code(text, false);
    assert_eq!(blanked.lines().count(), 3);
    assert!(!blanked.contains("crate::x") && !blanked.contains("crate::y"));
    assert!(!blanked.contains('d') && !blanked.contains('q') && !blanked.contains('z'));
    assert!(blanked.contains("f<'a>") && blanked.ends_with("println!"));
    assert!(code(text, true).contains("\"crate::y\""));
    let wide = "\"τ·\" x // ∫";
    assert_eq!(code(wide, false).len(), wide.len());
    let paths: Vec<String> = crate_paths("use crate::{machine::x, study, present::{a, b}};")
        .into_iter()
        .map(|(_, n)| n)
        .collect();
    assert_eq!(paths, ["machine", "study", "present"]);
}

/// Where a fixed precision may be written: the one number formatter.
const FORMATTER: &str = "src/machine/number.rs";

/// A format spec with a fixed precision (`{v:.4}`, `{:.2}`, `{:+.1}`),
/// but not `{v:.11e}` (rounding to 12 digits through text, not display).
fn fixed_precision(spec: &str) -> bool {
    let Some(rest) = spec.split_once(':').map(|(_, r)| r) else {
        return false;
    };
    let rest = rest.trim_start_matches(['+', '-', '0']);
    let Some(digits) = rest.strip_prefix('.') else {
        return false;
    };
    let digits = digits.trim_end_matches('}');
    !digits.is_empty() && digits.chars().all(|c| c.is_ascii_digit())
}

#[test]
fn numbers_are_shown_only_through_the_one_formatter() {
    let mut problems = Vec::new();
    for s in sources(Path::new("src")) {
        if s.path == FORMATTER {
            continue;
        }
        let text = code(&s.text, true);
        for (at, _) in text.match_indices('{') {
            let Some(len) = text[at..].find('}') else {
                continue;
            };
            let spec = &text[at..=at + len];
            if spec.len() < 24 && !spec.contains(' ') && fixed_precision(spec) {
                problems.push(format!(
                    "{}:{}: `{spec}` fixes a precision: show the number with present::show and its Quantity ({FORMATTER})",
                    s.path,
                    line_of(&text, at)
                ));
            }
        }
    }
    assert!(problems.is_empty(), "\n{}\n", problems.join("\n"));
}

#[test]
fn the_precision_check_tells_fixed_precisions_apart() {
    for spec in ["{v:.4}", "{:.2}", "{:+.1}", "{at:.3}"] {
        assert!(fixed_precision(spec), "{spec}");
    }
    for spec in ["{v:.11e}", "{v}", "{:>12}", "{:<10}", "{name}", "{:?}"] {
        assert!(!fixed_precision(spec), "{spec}");
    }
}

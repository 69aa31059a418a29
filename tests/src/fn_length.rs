//! The length of every function outside tests, read from the source as text: a `fn` item's
//! lines from its `fn` line to its closing brace. Strings, raw strings, character literals and
//! comments are skipped when the braces are counted, and a `#[cfg(test)]` item (a test module)
//! is left out with everything in it. `tests/function_length.rs` holds the limit.

use std::path::{Path, PathBuf};

/// One function: where it is and how many lines it spans.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FnLength {
    /// The file, relative to the repository root.
    pub file: String,
    /// The function's name.
    pub name: String,
    /// Its first line (1-based).
    pub line: usize,
    /// Lines from the `fn` line to the closing brace.
    pub lines: usize,
}

/// Every function of the `.rs` files under `dirs` (relative to `root`), test code left out:
/// `tests/` folders, `tests.rs` and `*_tests.rs` files, `benches/`, and `#[cfg(test)]` items.
pub fn function_lengths(root: &Path, dirs: &[&str]) -> Vec<FnLength> {
    let mut files = Vec::new();
    for d in dirs {
        collect(&root.join(d), &mut files);
    }
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let rel = f.strip_prefix(root).unwrap_or(&f).to_string_lossy().replace('\\', "/");
        let Ok(text) = std::fs::read_to_string(&f) else {
            continue;
        };
        out.extend(lengths_in(&text).into_iter().map(|(name, line, lines)| FnLength {
            file: rel.clone(),
            name,
            line,
            lines,
        }));
    }
    out
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        if p.is_dir() {
            if !matches!(name.as_str(), "tests" | "benches" | "target" | "examples") {
                collect(&p, out);
            }
        } else if name.ends_with(".rs") && name != "tests.rs" && !name.ends_with("_tests.rs") {
            out.push(p);
        }
    }
}

/// The source with comments and the contents of strings and character literals blanked out
/// (newlines kept), so that braces and `fn` are only the code's.
fn code_only(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < c.len() {
        i = match c[i] {
            '/' if c.get(i + 1) == Some(&'/') => {
                while i < c.len() && c[i] != '\n' {
                    out.push(' ');
                    i += 1;
                }
                i
            }
            '/' if c.get(i + 1) == Some(&'*') => block_comment(&c, i, &mut out),
            'r' if (c.get(i + 1) == Some(&'"') || c.get(i + 1) == Some(&'#'))
                && (i == 0 || !(c[i - 1].is_alphanumeric() || c[i - 1] == '_')) =>
            {
                raw_string(&c, i, &mut out)
            }
            '"' => string(&c, i, &mut out),
            '\'' => char_literal(&c, i, &mut out),
            ch => {
                out.push(ch);
                i + 1
            }
        };
    }
    out
}

/// A character blanked: newlines kept, everything else a space.
fn blank(ch: char) -> char {
    if ch == '\n' { '\n' } else { ' ' }
}

/// Blanks the (nested) block comment that starts at `i`; the index after it.
fn block_comment(c: &[char], mut i: usize, out: &mut String) -> usize {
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
            out.push(blank(c[i]));
            i += 1;
        }
    }
    i
}

/// Blanks the raw string r"..." or r#"..."# that starts at `i` (an `r` that starts none is
/// kept); the index after it.
fn raw_string(c: &[char], mut i: usize, out: &mut String) -> usize {
    let mut j = i + 1;
    let mut hashes = 0;
    while c.get(j) == Some(&'#') {
        hashes += 1;
        j += 1;
    }
    if c.get(j) != Some(&'"') {
        out.push(c[i]);
        return i + 1;
    }
    for _ in i..=j {
        out.push(' ');
    }
    i = j + 1;
    while i < c.len() {
        if c[i] == '"' && (0..hashes).all(|h| c.get(i + 1 + h) == Some(&'#')) {
            for _ in 0..=hashes {
                out.push(' ');
            }
            return i + 1 + hashes;
        }
        out.push(blank(c[i]));
        i += 1;
    }
    i
}

/// Blanks the string literal that starts at `i` (its escapes included); the index after it.
fn string(c: &[char], mut i: usize, out: &mut String) -> usize {
    out.push(' ');
    i += 1;
    while i < c.len() && c[i] != '"' {
        if c[i] == '\\' && i + 1 < c.len() {
            out.push(' ');
            out.push(blank(c[i + 1]));
            i += 2;
            continue;
        }
        out.push(blank(c[i]));
        i += 1;
    }
    out.push(' ');
    i + 1
}

/// Blanks the character literal ('x', '\n', '\u{..}') at `i`; a lifetime ('a) is kept. The
/// index after it.
fn char_literal(c: &[char], i: usize, out: &mut String) -> usize {
    let end = if c.get(i + 1) == Some(&'\\') {
        (i + 2..c.len().min(i + 12)).find(|&k| c[k] == '\'')
    } else if c.get(i + 2) == Some(&'\'') {
        Some(i + 2)
    } else {
        None
    };
    match end {
        Some(e) => {
            for _ in i..=e {
                out.push(' ');
            }
            e + 1
        }
        None => {
            out.push('\'');
            i + 1
        }
    }
}

/// (name, first line, lines) of each function with a body in `text`, outside `#[cfg(test)]`
/// items.
fn lengths_in(text: &str) -> Vec<(String, usize, usize)> {
    let code = code_only(text);
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k < lines.len() {
        let l = lines[k].trim_start();
        if l.starts_with("#[cfg(test)]") {
            // Skip the item the attribute is on: to the end of its braces (or its `;`).
            k = item_end(&lines, k + 1).map_or(lines.len(), |e| e + 1);
            continue;
        }
        if let Some(name) = fn_name(l) {
            match item_end(&lines, k) {
                Some(end) if lines[k..=end].iter().any(|x| x.contains('{')) && !body_less(&lines, k) => {
                    out.push((name, k + 1, end - k + 1));
                    // Nested functions are counted within their parent only.
                    k = end + 1;
                    continue;
                }
                _ => {}
            }
        }
        k += 1;
    }
    out
}

/// The name after `fn` when the line declares a function.
fn fn_name(line: &str) -> Option<String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let at = words.iter().position(|w| *w == "fn")?;
    // Only modifiers may come before `fn`.
    let modifiers = [
        "pub",
        "pub(crate)",
        "pub(super)",
        "const",
        "async",
        "unsafe",
        "extern",
        "\"C\"",
    ];
    if !words[..at]
        .iter()
        .all(|w| modifiers.contains(w) || w.starts_with("pub(") || w.is_empty())
    {
        return None;
    }
    let rest = words.get(at + 1)?;
    let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
    (!name.is_empty()).then_some(name)
}

/// A declaration without a body (a trait's `fn f(&self);`): its `;` comes before any `{`
/// (a `;` inside brackets or parentheses, as in `[f64; 3]`, is the signature's).
fn body_less(lines: &[&str], start: usize) -> bool {
    let mut nesting = 0i64;
    for l in &lines[start..] {
        for ch in l.chars() {
            match ch {
                '[' | '(' => nesting += 1,
                ']' | ')' => nesting -= 1,
                '{' => return false,
                ';' if nesting <= 0 => return true,
                _ => {}
            }
        }
    }
    true
}

/// The line where the item starting at `start` ends: its braces balanced, or its `;` when
/// it has none.
fn item_end(lines: &[&str], start: usize) -> Option<usize> {
    let mut depth = 0i64;
    let mut nesting = 0i64;
    let mut opened = false;
    for (k, l) in lines.iter().enumerate().skip(start) {
        for ch in l.chars() {
            match ch {
                '{' => {
                    depth += 1;
                    opened = true;
                }
                '}' => depth -= 1,
                '[' | '(' => nesting += 1,
                ']' | ')' => nesting -= 1,
                ';' if !opened && depth == 0 && nesting <= 0 => return Some(k),
                _ => {}
            }
        }
        if opened && depth <= 0 {
            return Some(k);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_array_type_in_the_signature_does_not_end_the_function() {
        let text = "fn a(x: [f64; 3]) -> [u8; 2] {\n    let y = 1;\n    [0, 1]\n}\ntrait T {\n    fn b(&self, x: [f64; 2]);\n}\n";
        let found = lengths_in(text);
        assert_eq!(found, [("a".to_string(), 1, 4)]);
    }

    #[test]
    fn strings_comments_and_test_modules_do_not_count() {
        let text = "fn a() {\n    let s = \"}\";\n    let c = '}';\n    // }\n    let r = r#\"}\"#;\n}\n\
                    trait T {\n    fn b(&self);\n}\n\
                    #[cfg(test)]\nmod tests {\n    fn c() {\n    }\n}\n\
                    pub(crate) fn d<'a>(x: &'a str) -> &'a str {\n    x\n}\n";
        let got = lengths_in(text);
        assert_eq!(got, vec![("a".to_string(), 1, 6), ("d".to_string(), 15, 3)]);
    }
}

//! The structure's rules, read from the source as text (no compiler): which crate may depend on
//! which, which top-level module of a crate may use which, and that no two files of a crate
//! use each other round a loop. `tests/tiers.rs` holds the tables and runs the checks on the
//! repository; the functions here take a folder, so that a test can plant an upward import in
//! a copy and see it refused.
//!
//! What counts as a use: a path that starts with `crate::`, `super::` or `self::` (in a `use`
//! or inline), outside comments and outside test code (a `#[cfg(test)]` module, inline or in
//! its own file, and the item after a `#[cfg(test)]` attribute). A file's module is its path
//! under `src/` (`sim/step.rs` is `sim::step`, `sim/mod.rs` is `sim`); a path resolves to the
//! deepest module file it names. Uses between a module and its own ancestors (a child reading
//! `super::Thing`, a parent naming its child) are the module tree itself and do not count as
//! loops; uses between siblings and cousins do. A use through a parent's re-export
//! (`super::SimData` where `sim/mod.rs` re-exports `data::SimData`) counts as a use of the
//! parent: such a loop is not seen.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// One source file of a crate: its module path and its text with comments and test code removed.
#[derive(Clone, Debug)]
pub struct SourceFile {
    /// The file, relative to the crate's `src/`.
    pub rel: PathBuf,
    /// Module path segments (`["sim", "step"]`; empty for `lib.rs`).
    pub module: Vec<String>,
    /// The non-test code, comments removed.
    pub code: String,
}

/// A use of one module by another: the using file, and the module path it names.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct ModuleUse {
    /// The using file, relative to `src/`.
    pub from_file: PathBuf,
    /// The using file's module.
    pub from: Vec<String>,
    /// The module used (the deepest module file the path names).
    pub to: Vec<String>,
}

/// Reads every `.rs` file under `src_dir` that is not test code.
pub fn read_crate(src_dir: &Path) -> std::io::Result<Vec<SourceFile>> {
    let mut files = Vec::new();
    collect(src_dir, &mut files)?;
    files.sort();
    let mut test_files = BTreeSet::new();
    let mut texts = BTreeMap::new();
    for f in &files {
        let text = std::fs::read_to_string(f)?;
        for declared in test_module_files(f, &text) {
            test_files.insert(declared);
        }
        texts.insert(f.clone(), text);
    }
    // A file below a test module's folder is test code too.
    let is_test = |f: &Path| {
        test_files.iter().any(|t| {
            f == t || {
                let dir = t.with_extension("");
                f.starts_with(&dir)
            }
        })
    };
    let mut out = Vec::new();
    for (f, text) in texts {
        if is_test(&f) {
            continue;
        }
        let rel = f.strip_prefix(src_dir).unwrap_or(&f).to_path_buf();
        out.push(SourceFile {
            module: module_of(&rel),
            rel,
            code: strip_test_code(&strip_comments(&text)),
        });
    }
    Ok(out)
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        if p.is_dir() {
            // A crate's own programs (`src/bin/`) are crates of their own.
            if p.file_name().is_some_and(|n| n != "bin") {
                collect(&p, out)?;
            }
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    Ok(())
}

/// `sim/step.rs` -> `[sim, step]`; `sim/mod.rs` -> `[sim]`; `lib.rs`, `main.rs` -> `[]`.
pub fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|l| l == "mod") || (parts.len() == 1 && (parts[0] == "lib" || parts[0] == "main")) {
        parts.pop();
    }
    parts
}

/// The files of the modules that `file` declares under `#[cfg(test)]` (`mod tests;`, with or
/// without a `#[path = "..."]`).
fn test_module_files(file: &Path, text: &str) -> Vec<PathBuf> {
    let dir = file.parent().unwrap_or(Path::new("."));
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Children of `a/b.rs` live in `a/b/`; of `a/mod.rs` or `lib.rs` in `a/`.
    let child_dir = if stem == "mod" || stem == "lib" || stem == "main" {
        dir.to_path_buf()
    } else {
        dir.join(&stem)
    };
    let lines: Vec<&str> = text.lines().map(str::trim).collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        if *l != "#[cfg(test)]" {
            continue;
        }
        let mut path_attr = None;
        let mut j = i + 1;
        while j < lines.len() && lines[j].starts_with("#[") {
            if let Some(rest) = lines[j].strip_prefix("#[path = \"") {
                path_attr = rest.split('"').next().map(str::to_string);
            }
            j += 1;
        }
        let Some(decl) = lines.get(j) else { continue };
        let decl = decl.trim_start_matches("pub(crate) ").trim_start_matches("pub ");
        if let Some(name) = decl.strip_prefix("mod ").and_then(|r| r.strip_suffix(';')) {
            out.push(match &path_attr {
                // `#[path]` is relative to the declaring file's folder.
                Some(p) => dir.join(p),
                None => child_dir.join(format!("{}.rs", name.trim())),
            });
        }
    }
    out
}

/// The text without `//` and `/* */` comments (string literals kept as they are, so a `//`
/// inside one ends the line early: harmless for finding paths).
pub fn strip_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut in_block = 0usize;
    for line in text.lines() {
        let mut rest = line;
        let mut kept = String::new();
        loop {
            if in_block > 0 {
                match rest.find("*/") {
                    Some(k) => {
                        in_block -= 1;
                        rest = &rest[k + 2..];
                    }
                    None => break,
                }
            } else {
                let line_comment = rest.find("//");
                let block = rest.find("/*");
                match (line_comment, block) {
                    (Some(a), Some(b)) if b < a => {
                        kept.push_str(&rest[..b]);
                        in_block += 1;
                        rest = &rest[b + 2..];
                    }
                    (None, Some(b)) => {
                        kept.push_str(&rest[..b]);
                        in_block += 1;
                        rest = &rest[b + 2..];
                    }
                    (Some(a), _) => {
                        kept.push_str(&rest[..a]);
                        break;
                    }
                    (None, None) => {
                        kept.push_str(rest);
                        break;
                    }
                }
            }
        }
        out.push_str(&kept);
        out.push('\n');
    }
    out
}

/// The text without test code: an inline `#[cfg(test)] mod NAME { ... }` (to its closing
/// brace) and the item or statement after any other `#[cfg(test)]` (to its `;` or its block's
/// end).
pub fn strip_test_code(code: &str) -> String {
    let mut out = String::with_capacity(code.len());
    let mut rest = code;
    while let Some(k) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..k]);
        rest = &rest[k + "#[cfg(test)]".len()..];
        // Skip the attributed item: up to a `;` at depth 0, or the end of its first block.
        let mut depth = 0i32;
        let mut end = rest.len();
        for (i, ch) in rest.char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = i + 1;
                        break;
                    }
                }
                ';' if depth == 0 => {
                    end = i + 1;
                    break;
                }
                _ => {}
            }
        }
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

/// The module paths that `code` names from `module` (`crate::a::b`, `super::x`, `self::y`,
/// with `{ ... }` groups expanded one level deep).
pub fn named_paths(module: &[String], code: &str) -> Vec<Vec<String>> {
    let bytes = code.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts_word =
            i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_' || bytes[i - 1] == b':');
        let head = ["crate::", "super::", "self::"]
            .into_iter()
            .find(|h| code[i..].starts_with(h));
        match head {
            Some(h) if starts_word => {
                let mut base: Vec<String> = match h {
                    "crate::" => Vec::new(),
                    _ => module.to_vec(),
                };
                let mut j = i + h.len();
                if h == "super::" {
                    base.pop();
                    // `super::super::...`
                    while code[j..].starts_with("super::") {
                        base.pop();
                        j += "super::".len();
                    }
                }
                let (paths, next) = parse_tree(code, j);
                for p in paths {
                    let mut full = base.clone();
                    full.extend(p);
                    out.push(full);
                }
                i = next.max(i + 1);
            }
            _ => i += 1,
        }
    }
    out
}

/// Parses `a::b::{c, d::e}` at `start`: the paths it names (segments) and where it ends.
fn parse_tree(code: &str, start: usize) -> (Vec<Vec<String>>, usize) {
    let mut segments = Vec::new();
    let mut j = start;
    loop {
        let rest = &code[j..];
        let trimmed = rest.trim_start();
        j += rest.len() - trimmed.len();
        if trimmed.starts_with('{') {
            let mut paths = Vec::new();
            j += 1;
            loop {
                let (inner, next) = parse_tree(code, j);
                for p in inner {
                    let mut full = segments.clone();
                    full.extend(p);
                    paths.push(full);
                }
                j = next;
                let rest = code[j..].trim_start();
                j = code.len() - rest.len();
                if rest.starts_with(',') {
                    j += 1;
                } else {
                    if rest.starts_with('}') {
                        j += 1;
                    }
                    break;
                }
                if code[j..].trim_start().starts_with('}') {
                    j = code.len() - code[j..].trim_start().len() + 1;
                    break;
                }
            }
            return (paths, j);
        }
        let len = trimmed
            .char_indices()
            .find(|(_, c)| !(c.is_alphanumeric() || *c == '_'))
            .map_or(trimmed.len(), |(k, _)| k);
        if len == 0 {
            return (vec![segments], j);
        }
        segments.push(trimmed[..len].to_string());
        j += len;
        if code[j..].starts_with("::") {
            j += 2;
        } else {
            return (vec![segments], j);
        }
    }
}

/// Every use of one module by a file of another, resolved to the deepest module file named.
pub fn module_uses(files: &[SourceFile]) -> Vec<ModuleUse> {
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| f.module.clone()).collect();
    let mut out = BTreeSet::new();
    for f in files {
        for path in named_paths(&f.module, &f.code) {
            let to = (0..=path.len())
                .rev()
                .map(|k| path[..k].to_vec())
                .find(|p| modules.contains(p))
                .unwrap_or_default();
            if to != f.module {
                out.insert(ModuleUse {
                    from_file: f.rel.clone(),
                    from: f.module.clone(),
                    to,
                });
            }
        }
    }
    out.into_iter().collect()
}

/// A use that breaks a crate's tier table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TierViolation {
    /// The using file, relative to `src/`.
    pub file: PathBuf,
    /// Its top-level module and tier.
    pub from: (String, usize),
    /// The module it uses and that module's tier.
    pub to: (String, usize),
}

impl std::fmt::Display for TierViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: `{}` (tier {}) uses `{}` (tier {}): a module may use only modules of lower tiers",
            self.file.display(),
            self.from.0,
            self.from.1,
            self.to.0,
            self.to.1
        )
    }
}

/// Checks that each top-level module uses only top-level modules of strictly lower tiers
/// (`tiers[0]` is the bottom). Returns the violations, and the top-level modules that the table
/// does not place (so that a new module cannot slip past the check).
pub fn check_tiers(files: &[SourceFile], tiers: &[&[&str]]) -> (Vec<TierViolation>, Vec<String>) {
    let tier_of = |m: &str| tiers.iter().position(|t| t.contains(&m));
    let mut violations = Vec::new();
    let mut unplaced = BTreeSet::new();
    for f in files {
        if let Some(top) = f.module.first()
            && tier_of(top).is_none()
        {
            unplaced.insert(top.clone());
        }
    }
    for u in module_uses(files) {
        let (Some(from), Some(to)) = (u.from.first(), u.to.first()) else {
            continue;
        };
        if from == to {
            continue;
        }
        let (Some(tf), Some(tt)) = (tier_of(from), tier_of(to)) else {
            unplaced.insert(to.clone());
            continue;
        };
        if tt >= tf {
            violations.push(TierViolation {
                file: u.from_file.clone(),
                from: (from.clone(), tf),
                to: (to.clone(), tt),
            });
        }
    }
    (violations, unplaced.into_iter().collect())
}

/// Tarjan's strongly connected components of a graph given by its out-edges.
struct Tarjan<'a> {
    edges: &'a [BTreeSet<usize>],
    index: Vec<Option<usize>>,
    low: Vec<usize>,
    on_stack: Vec<bool>,
    stack: Vec<usize>,
    next: usize,
    out: Vec<Vec<usize>>,
}
impl Tarjan<'_> {
    fn visit(&mut self, v: usize) {
        self.index[v] = Some(self.next);
        self.low[v] = self.next;
        self.next += 1;
        self.stack.push(v);
        self.on_stack[v] = true;
        let edges = self.edges;
        for &w in &edges[v] {
            match self.index[w] {
                None => {
                    self.visit(w);
                    self.low[v] = self.low[v].min(self.low[w]);
                }
                Some(iw) if self.on_stack[w] => self.low[v] = self.low[v].min(iw),
                _ => {}
            }
        }
        if Some(self.low[v]) == self.index[v] {
            let mut component = Vec::new();
            while let Some(w) = self.stack.pop() {
                self.on_stack[w] = false;
                component.push(w);
                if w == v {
                    break;
                }
            }
            if component.len() > 1 {
                self.out.push(component);
            }
        }
    }
}

/// The strongly connected components of more than one node (the loops) of the graph `edges`.
fn loops_of(edges: &[BTreeSet<usize>]) -> Vec<Vec<usize>> {
    let n = edges.len();
    let mut t = Tarjan {
        edges,
        index: vec![None; n],
        low: vec![0; n],
        on_stack: vec![false; n],
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in 0..n {
        if t.index[v].is_none() {
            t.visit(v);
        }
    }
    t.out
}

/// Loops of files that use each other (uses between a module and its ancestors left out):
/// each loop as its files, relative to `src/`.
pub fn file_loops(files: &[SourceFile]) -> Vec<Vec<PathBuf>> {
    let index: BTreeMap<&Vec<String>, usize> = files.iter().enumerate().map(|(i, f)| (&f.module, i)).collect();
    let n = files.len();
    let mut edges = vec![BTreeSet::new(); n];
    for u in module_uses(files) {
        let ancestor = u.to.len() <= u.from.len() && u.from[..u.to.len()] == u.to[..]
            || u.from.len() <= u.to.len() && u.to[..u.from.len()] == u.from[..];
        if ancestor {
            continue;
        }
        if let (Some(&a), Some(&b)) = (index.get(&u.from), index.get(&u.to)) {
            edges[a].insert(b);
        }
    }
    let mut loops: Vec<Vec<PathBuf>> = loops_of(&edges)
        .into_iter()
        .map(|c| {
            let mut files: Vec<PathBuf> = c.into_iter().map(|i| files[i].rel.clone()).collect();
            files.sort();
            files
        })
        .collect();
    loops.sort();
    loops
}

/// The workspace crates that `manifest` (a Cargo.toml's text) depends on in `[dependencies]`
/// (and its target-specific variants; dev-dependencies are the tests' and may point anywhere).
pub fn normal_dependencies(manifest: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_deps = false;
    for line in manifest.lines() {
        let l = line.trim();
        if l.starts_with('[') {
            in_deps = l == "[dependencies]" || (l.starts_with("[target.") && l.ends_with(".dependencies]"));
            continue;
        }
        if in_deps && let Some((name, _)) = l.split_once(['=', '.']) {
            let name = name.trim();
            if !name.is_empty() && !name.starts_with('#') {
                out.push(name.to_string());
            }
        }
    }
    out
}

/// Every package that `root` depends on, directly or not, from a Cargo.lock's text.
pub fn locked_closure(lock: &str, root: &str) -> BTreeSet<String> {
    let mut deps: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut current: Option<String> = None;
    let mut in_deps = false;
    for line in lock.lines() {
        let l = line.trim();
        if l == "[[package]]" {
            current = None;
            in_deps = false;
        } else if let Some(name) = l.strip_prefix("name = \"") {
            let name = name.trim_end_matches('"').to_string();
            deps.entry(name.clone()).or_default();
            current = Some(name);
        } else if l.starts_with("dependencies = [") {
            in_deps = true;
        } else if in_deps && l == "]" {
            in_deps = false;
        } else if in_deps && let (Some(c), Some(d)) = (&current, l.strip_prefix('"')) {
            // "name" or "name version": the first word.
            let d = d.trim_end_matches(',').trim_end_matches('"');
            let d = d.split(' ').next().unwrap_or(d).to_string();
            deps.entry(c.clone()).or_default().push(d);
        }
    }
    let mut seen = BTreeSet::new();
    let mut todo = vec![root.to_string()];
    while let Some(p) = todo.pop() {
        for d in deps.get(&p).into_iter().flatten() {
            if seen.insert(d.clone()) {
                todo.push(d.clone());
            }
        }
    }
    seen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_in_groups_and_supers_resolve() {
        let module = vec!["sim".to_string(), "step".to_string()];
        let code = "use crate::{contact::Surface, control::{inner::tde, Controller}};\nlet x = super::data::SimData::new();\nuse super::super::metrics;";
        let paths = named_paths(&module, code);
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert!(paths.contains(&s(&["contact", "Surface"])), "{paths:?}");
        assert!(paths.contains(&s(&["control", "inner", "tde"])), "{paths:?}");
        assert!(paths.contains(&s(&["control", "Controller"])), "{paths:?}");
        assert!(paths.contains(&s(&["sim", "data", "SimData", "new"])), "{paths:?}");
        assert!(paths.contains(&s(&["metrics"])), "{paths:?}");
    }

    #[test]
    fn test_code_and_comments_are_not_uses() {
        let code = "use crate::a::X; // crate::b::Y\n/* crate::c */\n#[cfg(test)]\nmod tests {\n use crate::d::Z;\n}\n#[cfg(test)]\nuse crate::e::W;\nfn f() {}\n";
        let stripped = strip_test_code(&strip_comments(code));
        let paths = named_paths(&[], &stripped);
        assert_eq!(paths, vec![vec!["a".to_string(), "X".to_string()]], "{stripped}");
    }
}

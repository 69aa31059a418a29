//! A pre-pass over a URDF's text: namespace prefixes used without their `xmlns:` declaration
//! (a vendor file's `forcelab:drive` without `xmlns:forcelab`), which an XML parser refuses,
//! declared on the `<robot>` tag with a warning each.

use super::EXTENSION_NAMESPACE;
use crate::description::{LoadWarning, WarningKind};

/// The text with each namespace prefix it uses undeclared (a vendor file's `forcelab:drive`
/// without `xmlns:forcelab`) declared on its `<robot>` tag, on the same line (so every line
/// number stays), and a warning for each; the text unchanged where every prefix is declared or
/// the XML has another error (which the parse then reports).
pub(super) fn declare_undeclared_prefixes(text: &str) -> (String, Vec<LoadWarning>) {
    let mut out = text.to_string();
    let mut warnings = Vec::new();
    for _ in 0..16 {
        let Err(roxmltree::Error::UnknownNamespace(prefix, pos)) = roxmltree::Document::parse(&out) else {
            break;
        };
        let Some(at) = robot_tag_end_of_name(&out) else {
            break;
        };
        let namespace = if prefix == "forcelab" {
            EXTENSION_NAMESPACE.to_string()
        } else {
            format!("urn:forcelab:undeclared:{prefix}")
        };
        out.insert_str(at, &format!(" xmlns:{prefix}=\"{namespace}\""));
        let meaning = if prefix == "forcelab" {
            "read as ForceLab's extensions"
        } else {
            "declared as a namespace of its own (its elements are not read)"
        };
        warnings.push(LoadWarning {
            kind: WarningKind::UndeclaredPrefix,
            line: pos.row,
            message: format!(
                "the prefix '{prefix}:' is used but not declared (no xmlns:{prefix} on <robot>); {meaning}"
            ),
        });
    }
    (out, warnings)
}

/// Where the root `<robot` tag's name ends (the place for an attribute), if there is one.
fn robot_tag_end_of_name(text: &str) -> Option<usize> {
    let mut from = 0;
    while let Some(i) = text[from..].find("<robot") {
        let end = from + i + "<robot".len();
        if text[end..].starts_with(|c: char| c.is_whitespace() || c == '>' || c == '/') {
            return Some(end);
        }
        from = end;
    }
    None
}

//! The URDF as XML, before `urdf_rs` reads it: well-formedness with the line and column
//! of the first problem (the parser `urdf_rs` uses reports none), and what only the XML
//! tells (which links write an `<inertial>` element; `urdf_rs` fills a missing one with
//! zeros).

use std::collections::HashSet;

/// What the XML says beyond `urdf_rs`'s reading.
#[derive(Debug, Clone, Default)]
pub(crate) struct XmlFacts {
    /// Names of the `<link>` elements that have an `<inertial>` child.
    pub links_with_inertial: HashSet<String>,
}

/// Check that `text` is well-formed XML; the error is `line L, column C: reason`.
pub(crate) fn check(text: &str) -> Result<XmlFacts, String> {
    let options = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    let doc = match roxmltree::Document::parse_with_options(text, options) {
        Ok(doc) => doc,
        Err(e) => return Err(describe(text, &e)),
    };
    let mut facts = XmlFacts::default();
    let root = doc.root_element();
    for link in root.children().filter(|n| n.has_tag_name("link")) {
        if link.children().any(|n| n.has_tag_name("inertial")) {
            if let Some(name) = link.attribute("name") {
                facts.links_with_inertial.insert(name.to_owned());
            }
        }
    }
    Ok(facts)
}

fn describe(text: &str, e: &roxmltree::Error) -> String {
    use roxmltree::Error as E;
    match e {
        // roxmltree gives these no position (1:1): say where the text ends and which
        // element is still open there.
        E::UnexpectedEndOfStream | E::UnclosedRootNode | E::NoRootNode => {
            let (line, column) = end_position(text);
            let open = match innermost_open_element(text) {
                Some((name, l, c)) => {
                    format!(" inside <{name}> opened at line {l}, column {c}")
                }
                None if matches!(e, E::NoRootNode) => " with no root element".to_owned(),
                None => String::new(),
            };
            format!("line {line}, column {column}: the XML ends{open} (truncated file?)")
        }
        _ => {
            let pos = e.pos();
            let message = e.to_string();
            let message = message
                .strip_suffix(&format!(" at {}:{}", pos.row, pos.col))
                .map(str::to_owned)
                .unwrap_or_else(|| message.replace(&format!(" at {}:{}", pos.row, pos.col), ""));
            format!("line {}, column {}: {message}", pos.row, pos.col)
        }
    }
}

/// Line and column (1-based, in characters) just after the last character.
fn end_position(text: &str) -> (usize, usize) {
    position_of(text, text.len())
}

fn position_of(text: &str, byte: usize) -> (usize, usize) {
    let before = &text[..byte];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    (line, before[start..].chars().count() + 1)
}

/// The innermost element still open at the end of `text`, with the line and column of
/// its start tag: a small scan of tags, skipping comments, processing instructions,
/// CDATA, declarations and quoted attribute values.
fn innermost_open_element(text: &str) -> Option<(String, usize, usize)> {
    let b = text.as_bytes();
    let mut open: Vec<(String, usize)> = Vec::new();
    let mut i = 0;
    let skip_to = |from: usize, end: &str| text[from..].find(end).map(|k| from + k + end.len());
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &text[i..];
        let next = if rest.starts_with("<!--") {
            skip_to(i + 4, "-->")
        } else if rest.starts_with("<![CDATA[") {
            skip_to(i + 9, "]]>")
        } else if rest.starts_with("<?") {
            skip_to(i + 2, "?>")
        } else if rest.starts_with("<!") {
            skip_to(i + 2, ">")
        } else {
            let closing = rest.starts_with("</");
            let name_start = i + if closing { 2 } else { 1 };
            let mut k = name_start;
            while k < b.len() && !b[k].is_ascii_whitespace() && !matches!(b[k], b'>' | b'/') {
                k += 1;
            }
            let name = text[name_start..k].to_owned();
            // The end of the tag, outside quoted values.
            let mut quote = None;
            let mut end = None;
            while k < b.len() {
                match (quote, b[k]) {
                    (None, q @ (b'"' | b'\'')) => quote = Some(q),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => {
                        end = Some(k);
                        break;
                    }
                    _ => {}
                }
                k += 1;
            }
            match end {
                None => {
                    // The text ends inside this tag.
                    if !closing && !name.is_empty() {
                        open.push((name, i));
                    }
                    None
                }
                Some(e) => {
                    if closing {
                        if let Some(p) = open.iter().rposition(|(n, _)| *n == name) {
                            open.truncate(p);
                        }
                    } else if b[e - 1] != b'/' && !name.is_empty() {
                        open.push((name, i));
                    }
                    Some(e + 1)
                }
            }
        };
        match next {
            Some(n) => i = n,
            None => break,
        }
    }
    let (name, at) = open.pop()?;
    let (line, column) = position_of(text, at);
    Some((name, line, column))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_truncated_file_names_the_end_and_the_open_element() {
        let text = "<robot name=\"x\">\n  <link name=\"a\">\n    <visual>";
        let e = check(text).unwrap_err();
        assert_eq!(
            e,
            "line 3, column 13: the XML ends inside <visual> opened at line 3, column 5 (truncated file?)"
        );
        let e = check("<robot name=\"x\"><link name=").unwrap_err();
        assert!(e.starts_with("line 1, column "), "{e}");
    }

    #[test]
    fn a_mismatched_tag_has_its_position() {
        let e = check("<robot>\n<link name=\"a\">\n</joint>\n</robot>").unwrap_err();
        assert!(e.starts_with("line 3, column "), "{e}");
        assert!(!e.contains(" at 3:"), "{e}");
    }

    #[test]
    fn inertial_elements_are_seen() {
        let f = check(
            "<?xml version=\"1.0\"?><!DOCTYPE robot><robot name=\"r\"><link name=\"a\"><inertial/></link><link name=\"b\"/></robot>",
        )
        .unwrap();
        assert!(f.links_with_inertial.contains("a"));
        assert!(!f.links_with_inertial.contains("b"));
    }
}

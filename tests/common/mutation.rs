//! Byte-level mutations of a text for the fuzz tests (deletions, insertions of tokens
//! of the format, byte flips).

use proptest::prelude::*;

/// The number of cases: `PROPTEST_CASES` when set, else `default`.
pub fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[derive(Debug, Clone)]
pub enum Edit {
    Delete { at: usize, len: usize },
    Insert { at: usize, token: usize },
    Flip { at: usize, byte: u8 },
}

/// Edits deleting up to `max_delete` bytes or inserting one of `tokens` tokens.
pub fn edit(tokens: usize, max_delete: usize) -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1usize..max_delete).prop_map(|(at, len)| Edit::Delete { at, len }),
        (any::<usize>(), 0..tokens).prop_map(|(at, token)| Edit::Insert { at, token }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Edit::Flip { at, byte }),
    ]
}

/// `text` with `edits` applied in order (positions wrap around the current length).
pub fn apply(text: &str, edits: &[Edit], tokens: &[&str]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for e in edits {
        let n = bytes.len().max(1);
        match *e {
            Edit::Delete { at, len } => {
                let a = (at % n).min(bytes.len());
                let b = (a + len).min(bytes.len());
                bytes.drain(a..b);
            }
            Edit::Insert { at, token } => {
                let a = (at % n).min(bytes.len());
                bytes.splice(a..a, tokens[token].bytes());
            }
            Edit::Flip { at, byte } => {
                if !bytes.is_empty() {
                    let a = at % bytes.len();
                    bytes[a] = byte;
                }
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

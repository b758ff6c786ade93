//! `semantics.txt`: one line per link, `link_N <joint word> <part name>`.

use std::collections::HashMap;
use std::path::Path;

use crate::error::{Error, Result};

/// Joint words PartNet-Mobility writes in the second column.
pub const JOINT_WORDS: [&str; 6] = ["hinge", "slider", "slider+", "static", "heavy", "free"];

/// One line of `semantics.txt`.
#[derive(Debug, Clone, PartialEq)]
pub struct SemanticEntry {
    pub link: String,
    pub joint_word: String,
    pub part_name: String,
    /// 1-based line in the file, for errors found later.
    pub line: usize,
}

/// Parses the file's text; blank lines are skipped, anything else must have three fields.
pub fn parse_semantics(path: &Path, text: &str) -> Result<HashMap<String, SemanticEntry>> {
    let mut entries = HashMap::new();
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        let err = |problem: String| Error::Semantics {
            path: path.to_path_buf(),
            line: i + 1,
            problem,
        };
        match fields.as_slice() {
            [] => continue,
            [link, word, name] => {
                if !JOINT_WORDS.contains(word) {
                    return Err(err(format!("unknown joint word `{word}`")));
                }
                let entry = SemanticEntry {
                    link: link.to_string(),
                    joint_word: word.to_string(),
                    part_name: name.to_string(),
                    line: i + 1,
                };
                if entries.insert(link.to_string(), entry).is_some() {
                    return Err(err(format!("link `{link}` is named twice")));
                }
            }
            _ => {
                return Err(err(format!(
                    "expected `link joint_word part_name`, found {} fields",
                    fields.len()
                )));
            }
        }
    }
    Ok(entries)
}

//! Bounded input: the caps on the size of a URDF file, the nesting depth of its elements and
//! the size of a mesh file, checked before any parser sees the bytes.
//!
//! 1. a file is read through `Read::take(cap + 1)`, so an endless source (`/dev/zero`, a FIFO
//!    that never closes) costs at most `cap + 1` bytes before it is refused; text given as a
//!    string is measured the same way;
//! 2. the nesting depth is measured by one flat scan over the markup (start tags, end tags,
//!    comments, CDATA sections, processing instructions and declarations, quoted attribute
//!    values), with a counter instead of recursion, before roxmltree or urdf-rs (whose
//!    recursive descent overflows the stack on deep nesting) run;
//! 3. a mesh file's size is taken from its metadata before it is opened for reading, and the
//!    read itself goes through `take(cap + 1)` as well.
//!
//! Cost: O(size of the file), no allocation beyond the text itself.

use crate::error::{Error, Result};
use std::io::Read;
use std::path::Path;

/// How to raise the file-size cap, for the error message.
const SIZE_OPTION: &str = "--max-file-size BYTES (LoadOptions::max_file_size)";
/// How to raise the depth cap, for the error message.
const DEPTH_OPTION: &str = "--max-depth N (LoadOptions::max_depth)";

/// The 1-based line of byte offset `at` (clamped to the text).
fn line_at(bytes: &[u8], at: usize) -> u64 {
    1 + bytes[..at.min(bytes.len())].iter().filter(|&&c| c == b'\n').count() as u64
}

fn too_large(file: &str, bytes: &[u8], cap: u64) -> Error {
    Error::UrdfLimit {
        file: file.to_string(),
        line: line_at(bytes, cap as usize),
        what: "the file size (read stopped there)".into(),
        limit: cap,
        option: SIZE_OPTION,
    }
}

/// Reads a URDF file of at most `cap` bytes as UTF-8 text.
pub(crate) fn read_capped(path: &Path, file: &str, cap: u64) -> Result<String> {
    let io = |e: std::io::Error| Error::io(file, e);
    let f = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    f.take(cap.saturating_add(1)).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > cap {
        return Err(too_large(file, &bytes, cap));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        Error::UrdfSyntax {
            file: file.to_string(),
            reason: format!("line {}: the file is not UTF-8 text (byte {at})", line_at(e.as_bytes(), at)),
        }
    })
}

/// Refuses URDF text longer than `cap` bytes.
pub(crate) fn check_size(text: &str, file: &str, cap: u64) -> Result<()> {
    if text.len() as u64 > cap { Err(too_large(file, text.as_bytes(), cap)) } else { Ok(()) }
}

/// The offset just past the first `pat` at or after `from`, or the end of the text.
fn skip_past(b: &[u8], from: usize, pat: &[u8]) -> usize {
    b[from.min(b.len())..].windows(pat.len()).position(|w| w == pat).map_or(b.len(), |p| from + p + pat.len())
}

/// The offset just past the `>` that closes a tag starting at `from`, skipping quoted values
/// (and, in a declaration, a bracketed internal subset); the end of the text when none does.
fn tag_end(b: &[u8], from: usize) -> usize {
    let mut quote = None;
    let mut brackets = 0usize;
    for (k, &c) in b[from..].iter().enumerate() {
        match (quote, c) {
            (Some(q), _) if c == q => quote = None,
            (Some(_), _) => {}
            (None, b'"' | b'\'') => quote = Some(c),
            (None, b'[') => brackets += 1,
            (None, b']') => brackets = brackets.saturating_sub(1),
            (None, b'>') if brackets == 0 => return from + k + 1,
            _ => {}
        }
    }
    b.len()
}

/// Refuses markup nested deeper than `cap` elements, naming the line of the first element
/// past the cap. Malformed markup is left to the XML parser, which runs next.
pub(crate) fn check_depth(text: &str, file: &str, cap: usize) -> Result<()> {
    let b = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    while let Some(p) = b[i..].iter().position(|&c| c == b'<') {
        let at = i + p;
        let rest = &b[at..];
        i = if rest.starts_with(b"<!--") {
            skip_past(b, at + 4, b"-->")
        } else if rest.starts_with(b"<![CDATA[") {
            skip_past(b, at + 9, b"]]>")
        } else if rest.starts_with(b"<?") {
            skip_past(b, at + 2, b"?>")
        } else if rest.starts_with(b"<!") {
            tag_end(b, at + 2)
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            tag_end(b, at + 2)
        } else {
            let end = tag_end(b, at + 1);
            let self_closing = end >= 2 && b[end - 1] == b'>' && b[end - 2] == b'/';
            if !self_closing {
                depth += 1;
                if depth > cap {
                    return Err(Error::UrdfLimit {
                        file: file.to_string(),
                        line: line_at(b, at),
                        what: format!("the nesting depth of the elements ({depth})"),
                        limit: cap as u64,
                        option: DEPTH_OPTION,
                    });
                }
            }
            end
        };
    }
    Ok(())
}

/// Reads a mesh file of at most `cap` bytes: its size is checked from the metadata before it
/// is read, and the read stops at `cap + 1` bytes (a device or a FIFO has no size to check).
/// Returns the bytes and the size; the bytes are empty when the size is over the cap.
pub(crate) fn read_mesh_capped(path: &Path, cap: u64) -> std::result::Result<(Vec<u8>, u64), String> {
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    let size = std::fs::metadata(path).map_err(err)?.len();
    if size > cap {
        return Ok((Vec::new(), size));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .map_err(err)?
        .take(cap.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(err)?;
    let n = bytes.len() as u64;
    if n > cap {
        bytes.clear();
    }
    Ok((bytes, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth_error(text: &str, cap: usize) -> Option<(u64, String)> {
        match check_depth(text, "t", cap) {
            Ok(()) => None,
            Err(Error::UrdfLimit { line, what, .. }) => Some((line, what)),
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn depth_counts_elements_not_comments_cdata_or_quoted_brackets() {
        let text = "<?xml version=\"1.0\"?>\n<!-- <a><b><c> -->\n<robot a=\"<x>\" b='/>'>\n<link>\
                    <![CDATA[<d><e>]]><visual/></link>\n</robot>";
        assert_eq!(depth_error(text, 2), None);
        let (line, what) = depth_error(text, 1).unwrap();
        assert_eq!(line, 4, "<link> opens on line 4");
        assert!(what.contains("(2)"), "{what}");
        // self-closing tags do not nest; end tags close
        assert_eq!(depth_error("<r><a/><a/><b></b><b></b></r>", 2), None);
        assert!(depth_error("<r><a><b/></a></r>", 1).is_some());
    }

    #[test]
    fn size_cap_names_the_line_where_reading_stopped() {
        let text = "<robot>\n<link/>\n<link/>\n</robot>";
        assert!(check_size(text, "t", text.len() as u64).is_ok());
        match check_size(text, "t", 10) {
            Err(Error::UrdfLimit { line, limit, .. }) => assert_eq!((line, limit), (2, 10)),
            other => panic!("{other:?}"),
        }
    }
}

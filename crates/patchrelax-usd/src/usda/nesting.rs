//! Containment of crafted `.usda` text: how deep it nests.
//!
//! openusd 0.6.0 parses text layers by recursive descent and composes prims recursively, one stack frame (or
//! more) per level: 10,000 nested prims or dictionaries overflow the main thread's stack, which aborts the process
//! ("fatal runtime error: stack overflow") with nothing to catch, and composing deep nesting is slow long before
//! that (measured in `docs/guarantees.md`). So every text layer the stage opens is scanned first, and one whose
//! brackets (`{`, `(`, `[`, outside strings, asset paths and comments) nest deeper than [`MAX_TEXT_DEPTH`] is
//! refused with the line where it does. Real scenes nest a few dozen levels.

/// Deepest bracket nesting accepted in a text layer (prims, metadata, dictionaries and arrays together).
pub const MAX_TEXT_DEPTH: usize = 256;

/// Check that the text layer `bytes` nests at most [`MAX_TEXT_DEPTH`] brackets deep.
pub fn check_text(bytes: &[u8]) -> Result<(), String> {
    let (mut depth, mut line, mut i) = (0usize, 1usize, 0usize);
    let n = bytes.len();
    // Skip to just after the next `close` (a string or asset path delimiter of 1 or 3 bytes), counting lines;
    // backslash escapes apply in strings, not in asset paths.
    let skip = |from: usize, close: &[u8], escapes: bool, line: &mut usize| -> usize {
        let mut j = from;
        while j < n {
            if bytes[j..].starts_with(close) {
                return j + close.len();
            }
            match bytes[j] {
                b'\\' if escapes => j += 1,
                b'\n' => *line += 1,
                _ => {}
            }
            j += 1;
        }
        n
    };
    while i < n {
        let c = bytes[i];
        i += 1;
        match c {
            b'\n' => line += 1,
            b'#' => {
                while i < n && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' | b'\'' => {
                let triple = [c; 3];
                i = if bytes[i - 1..].starts_with(&triple) {
                    skip(i + 2, &triple, true, &mut line)
                } else {
                    skip(i, &[c], true, &mut line)
                };
            }
            b'@' => {
                i = if bytes[i - 1..].starts_with(b"@@@") {
                    skip(i + 2, b"@@@", false, &mut line)
                } else {
                    skip(i, b"@", false, &mut line)
                };
            }
            b'{' | b'(' | b'[' => {
                depth += 1;
                if depth > MAX_TEXT_DEPTH {
                    return Err(format!("nests deeper than {MAX_TEXT_DEPTH} levels at line {line}"));
                }
            }
            b'}' | b')' | b']' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prims(depth: usize) -> String {
        format!("#usda 1.0\n{}{}", "def Xform \"a\" {\n".repeat(depth), "}\n".repeat(depth))
    }

    #[test]
    fn deep_prims_and_dictionaries_are_refused_at_the_line_where_they_get_too_deep() {
        assert_eq!(check_text(prims(MAX_TEXT_DEPTH).as_bytes()), Ok(()));
        let err = check_text(prims(MAX_TEXT_DEPTH + 1).as_bytes()).unwrap_err();
        assert_eq!(err, format!("nests deeper than 256 levels at line {}", MAX_TEXT_DEPTH + 2));
        let dict =
            format!("#usda 1.0\n(\n customData = {}{{}}{}\n)\n", "{ dictionary d = ".repeat(300), " }".repeat(300));
        assert!(check_text(dict.as_bytes()).unwrap_err().contains("at line 3"));
    }

    #[test]
    fn brackets_in_strings_asset_paths_and_comments_do_not_count() {
        let deep = "{".repeat(MAX_TEXT_DEPTH + 1);
        for quoted in [
            format!("\"{deep}\""),
            format!("'{deep}'"),
            format!("\"\"\"\n{deep}\n\"\"\""),
            format!("'''{deep}'''"),
            format!("\"a \\\" {deep}\""),
            format!("@./{deep}.usda@"),
            format!("@@@./{deep}@.usda@@@"),
            format!("# {deep}\n"),
        ] {
            let text = format!("#usda 1.0\ndef Xform \"a\" (doc = {quoted}\n) {{\n}}\n");
            assert_eq!(check_text(text.as_bytes()), Ok(()), "{quoted}");
        }
        // A string does not hide the brackets after it, and lines inside it are counted.
        let after = format!("#usda 1.0\n\"\"\"\n\n\"\"\" {}", "[".repeat(MAX_TEXT_DEPTH + 1));
        assert_eq!(check_text(after.as_bytes()).unwrap_err(), "nests deeper than 256 levels at line 4");
    }
}

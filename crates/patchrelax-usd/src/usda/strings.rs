//! Exact layer metadata through text layers. openusd 0.6.0's usda reader keeps a string's bytes between the quotes
//! as they are (Pixar's reader unescapes `\\`, `\n`, `\x41`…), parses `string[]` dictionary entries as `token[]`,
//! and its writer emits strings unescaped and `-0.0` as `0.0`. So a backslash path from a `.usdc` input came out
//! of a `.usda` output with a newline and a tab, a carriage return made the layer unreadable in pxr, and a `.usda`
//! input's escapes reached a `.usdc` output doubled.
//!
//! [`from_text`] turns a dictionary read from a text layer into the values Pixar's USD reads there (strings
//! unescaped, the entries the text declares `string[]` as string arrays); [`to_text`] prepares a dictionary for the
//! usda writer (strings escaped so that Pixar's reader gives them back exactly, `-0.0` stood in for by a marker)
//! and [`HeaderFix`] puts `-0.0` back in place of the marker in the written layer's metadata block.

use openusd::sdf::Value;
use std::collections::{HashMap, HashSet};

/// A string as Pixar's text reader evaluates its quoted contents (`TfEscapeString`): `\\`, `\"`, `\'`, `\a \b \f
/// \n \r \t \v`, `\xH[H]` and octal `\o[o[o]]`; any other escaped character stands for itself.
pub fn unescape(raw: &str) -> String {
    if !raw.contains('\\') {
        return raw.to_owned();
    }
    let b = raw.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] != b'\\' || i + 1 == b.len() {
            out.push(b[i]);
            i += 1;
            continue;
        }
        i += 1;
        let c = b[i];
        i += 1;
        match c {
            b'a' => out.push(0x07),
            b'b' => out.push(0x08),
            b'f' => out.push(0x0c),
            b'n' => out.push(b'\n'),
            b'r' => out.push(b'\r'),
            b't' => out.push(b'\t'),
            b'v' => out.push(0x0b),
            b'x' => {
                let digits = b[i..].iter().take(2).take_while(|d| d.is_ascii_hexdigit()).count();
                let text = std::str::from_utf8(&b[i..i + digits]).unwrap_or_default();
                out.push(u8::from_str_radix(text, 16).unwrap_or(0));
                i += digits;
            }
            b'0'..=b'7' => {
                let digits = 1 + b[i..].iter().take(2).take_while(|d| (b'0'..=b'7').contains(d)).count();
                let text = std::str::from_utf8(&b[i - 1..i - 1 + digits]).unwrap_or_default();
                out.push(u32::from_str_radix(text, 8).unwrap_or(0) as u8);
                i += digits - 1;
            }
            other => out.push(other),
        }
    }
    String::from_utf8(out).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
}

/// `s` spelled so that Pixar's text reader gives `s` back from between plain double quotes: backslashes doubled,
/// `\n`, `\r`, `\t`, quotes and other control characters as `\xHH`. The result holds no quote or newline, so
/// openusd's writer always puts it between `"…"` (it does not escape what it writes).
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '"' | '\'' => out.push_str(&format!("\\x{:02x}", c as u32)),
            c if (c as u32) < 0x20 || c as u32 == 0x7f => out.push_str(&format!("\\x{:02x}", c as u32)),
            c => out.push(c),
        }
    }
    out
}

/// The names of the dictionary entries declared `string[]` in the metadata block of usda `text` (the block
/// between the opening `(` and the first line that is just `)`). Names only: an entry of the same name declared
/// `token[]` in another nested dictionary of the same layer would be read as a string array too.
pub fn declared_string_arrays(text: &str) -> HashSet<String> {
    let header = text.split_once("\n)").map_or(text, |(h, _)| h);
    let mut out = HashSet::new();
    for line in header.lines() {
        let Some(rest) = line.trim_start().strip_prefix("string[]") else { continue };
        let rest = rest.trim_start();
        let name = match rest.chars().next() {
            Some(q @ ('"' | '\'')) => rest[1..].split(q).next().map(unescape),
            _ => rest.split(|c: char| c.is_whitespace() || c == '=').next().map(str::to_owned),
        };
        if let Some(name) = name.filter(|n| !n.is_empty()) {
            out.insert(name);
        }
    }
    out
}

/// A dictionary value read by openusd from a text layer, as Pixar's USD reads it there (see the module doc).
pub fn from_text(value: Value, string_arrays: &HashSet<String>) -> Value {
    from_text_named(value, None, string_arrays)
}

fn from_text_named(value: Value, name: Option<&str>, string_arrays: &HashSet<String>) -> Value {
    match value {
        Value::String(s) => Value::String(unescape(&s)),
        Value::StringVec(v) => Value::StringVec(v.iter().map(|s| unescape(s)).collect()),
        Value::TokenVec(v) if name.is_some_and(|n| string_arrays.contains(n)) => {
            Value::StringVec(v.iter().map(|s| unescape(s.as_str())).collect())
        }
        Value::TokenVec(v) => Value::TokenVec(v.iter().map(|s| unescape(s.as_str()).into()).collect()),
        Value::Token(t) => Value::Token(unescape(t.as_str()).into()),
        Value::Dictionary(d) => Value::Dictionary(
            d.into_iter()
                .map(|(k, v)| {
                    let k = unescape(&k);
                    let v = from_text_named(v, Some(&k), string_arrays);
                    (k, v)
                })
                .collect::<HashMap<_, _>>(),
        ),
        other => other,
    }
}

/// Candidates for the marker that stands in for `-0.0` while the usda writer runs (it prints `-0.0` as `0.0`).
const MARKERS: [f64; 3] = [-1.2345678901234567e-5, -7.654321098765432e-6, -3.141592653589793e-7];

/// A dictionary for openusd's usda writer: strings and keys [`escape`]d, each `-0.0` replaced by a marker. The
/// marker's text is returned when one was used; give it to [`HeaderFix`].
pub fn to_text(value: &Value) -> (Value, Option<String>) {
    let mut texts = Vec::new();
    collect(value, &mut texts);
    let marker = MARKERS.into_iter().find(|m| {
        let text = format!("{m}");
        !texts.iter().any(|t| t.contains(&text))
    });
    let mut used = false;
    let out = escaped(value, marker, &mut used);
    (out, marker.filter(|_| used).map(|m| format!("{m}")))
}

/// The text of every string, key and double in `value` (to pick a marker none of them holds).
fn collect(value: &Value, out: &mut Vec<String>) {
    match value {
        Value::String(s) => out.push(s.clone()),
        Value::StringVec(v) => out.extend(v.iter().cloned()),
        Value::TokenVec(v) => out.extend(v.iter().map(|t| t.as_str().to_owned())),
        Value::Token(t) => out.push(t.as_str().to_owned()),
        Value::Double(d) => out.push(format!("{d}")),
        Value::DoubleVec(v) => out.extend(v.iter().map(|d| format!("{d}"))),
        Value::Dictionary(d) => {
            for (k, v) in d {
                out.push(k.clone());
                collect(v, out);
            }
        }
        _ => {}
    }
}

fn escaped(value: &Value, marker: Option<f64>, used: &mut bool) -> Value {
    let mut zero = |d: f64| match marker {
        Some(m) if d == 0.0 && d.is_sign_negative() => {
            *used = true;
            m
        }
        _ => d,
    };
    match value {
        Value::String(s) => Value::String(escape(s)),
        Value::StringVec(v) => Value::StringVec(v.iter().map(|s| escape(s)).collect()),
        Value::TokenVec(v) => Value::TokenVec(v.iter().map(|t| escape(t.as_str()).into()).collect()),
        Value::Token(t) => Value::Token(escape(t.as_str()).into()),
        Value::Double(d) => Value::Double(zero(*d)),
        Value::DoubleVec(v) => Value::DoubleVec(v.iter().map(|&d| zero(d)).collect()),
        Value::Dictionary(d) => {
            Value::Dictionary(d.iter().map(|(k, v)| (escape(k), escaped(v, marker, used))).collect())
        }
        other => other.clone(),
    }
}

/// A writer that passes the usda text through, replacing `marker` with `-0.0` in the layer's metadata block
/// (everything up to the first line that is just `)`); the rest streams unchanged.
pub struct HeaderFix<W: std::io::Write> {
    out: W,
    marker: Option<String>,
    header: Vec<u8>,
}

impl<W: std::io::Write> HeaderFix<W> {
    pub fn new(out: W, marker: Option<String>) -> Self {
        Self { out, marker, header: Vec::new() }
    }

    /// Write what is still held (a layer without a closed metadata block) and return the writer.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.release()?;
        Ok(self.out)
    }

    fn release(&mut self) -> std::io::Result<()> {
        if let Some(marker) = self.marker.take() {
            let text = String::from_utf8_lossy(&self.header).replace(&marker, "-0.0");
            self.out.write_all(text.as_bytes())?;
            self.header.clear();
        }
        Ok(())
    }
}

impl<W: std::io::Write> std::io::Write for HeaderFix<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.marker.is_none() {
            return self.out.write(buf);
        }
        self.header.extend_from_slice(buf);
        if let Some(end) = self.header.windows(3).position(|w| w == b"\n)\n") {
            let rest = self.header.split_off(end + 3);
            self.release()?;
            self.out.write_all(&rest)?;
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_then_unescape_is_the_identity() {
        for s in [r"C:\shots\new\tree.ma", "a\nb\rc\td", "q\"u'o", "\x07\x1b\x7f", "é ✓", "\\\"", "\"\"\""] {
            let e = escape(s);
            assert!(!e.contains(['"', '\'', '\n', '\r']), "{e}");
            assert_eq!(unescape(&e), s);
        }
    }

    #[test]
    fn unescape_follows_pixar() {
        assert_eq!(unescape(r"a\\b\n\x41\101\q"), "a\\b\nAAq");
        assert_eq!(unescape(r"trailing\"), "trailing\\");
    }

    #[test]
    fn string_arrays_are_found_in_the_header_only() {
        let text = "#usda 1.0\n(\n    customLayerData = {\n        string[] a = [\"x\"]\n        token[] b = []\n        \
                    string[] \"odd key\" = []\n    }\n)\n\ndef \"X\" { string[] c = [] }\n";
        let found = declared_string_arrays(text);
        assert_eq!(found, ["a", "odd key"].into_iter().map(String::from).collect());
    }

    #[test]
    fn negative_zero_comes_back_through_the_header_fix() {
        let (v, marker) = to_text(&Value::Double(-0.0));
        let marker = marker.unwrap();
        assert_eq!(v, Value::Double(marker.parse().unwrap()));
        let mut w = HeaderFix::new(Vec::new(), Some(marker.clone()));
        use std::io::Write;
        write!(w, "#usda 1.0\n(\n    x = {marker}\n)\n\nover \"A\" {{ double y = {marker} }}\n").unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        assert_eq!(text, format!("#usda 1.0\n(\n    x = -0.0\n)\n\nover \"A\" {{ double y = {marker} }}\n"));
    }
}

//! Citations of the method stay inside the repository: no file names the specification the project started from
//! (it lives outside the repository), and every citation of the method resolves in docs/method.md: a section
//! (`§N`) or item (`§N.M`) anywhere in the workspace (the project's `§` always means the method's sections), and a
//! choice (`AN`) after `docs/method.md` on a line or anywhere in docs/method.md itself.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The method document, relative to the workspace root.
const DOC: &str = "docs/method.md";
/// The name of the outside specification, assembled so that this file does not contain it.
const OUTSIDE: &str = concat!("ALGO", "RITHM", ".md");
/// File types that carry citations: sources, headers, docs, test harness, manifests, scripts (also extensionless).
const SCANNED: &[&str] = &["rs", "md", "h", "hpp", "cpp", "cc", "py", "toml", "txt", "sh", "yml", "yaml", "usda"];

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("..")
}

/// Whether a directory holds no project files: git data, build output, caches, a Python virtual environment.
fn skipped(dir: &Path, name: &str) -> bool {
    matches!(name, ".git" | "target" | "node_modules" | "__pycache__")
        || name.ends_with("_cache")
        || dir.join("pyvenv.cfg").exists()
}

/// Every scanned file under `dir` (hidden project directories such as `.ci` included).
fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()));
    for entry in entries {
        let path = entry.expect("directory entry").path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if path.is_dir() {
            if !skipped(&path, name) {
                collect(&path, out);
            }
        } else if path.extension().and_then(|e| e.to_str()).is_none_or(|e| SCANNED.contains(&e)) {
            out.push(path);
        }
    }
}

/// What docs/method.md defines: sections `## N.`, their top-level numbered items `M.` and the choices `AN.`.
#[derive(Default)]
struct Defined {
    sections: BTreeSet<u32>,
    items: BTreeSet<(u32, u32)>,
    choices: BTreeSet<u32>,
}

/// The leading decimal number of `s` and the rest after it.
fn number(s: &str) -> Option<(u32, &str)> {
    let end = s.find(|c: char| !c.is_ascii_digit()).unwrap_or(s.len());
    if end == 0 {
        return None;
    }
    Some((s[..end].parse().ok()?, &s[end..]))
}

fn defined(doc: &str) -> Defined {
    let mut d = Defined::default();
    let mut section = None;
    for line in doc.lines() {
        if let Some((n, rest)) = line.strip_prefix("## ").and_then(number)
            && rest.starts_with(". ")
        {
            d.sections.insert(n);
            section = Some(n);
        } else if let Some((m, rest)) = number(line)
            && rest.starts_with(". ")
            && let Some(n) = section
        {
            d.items.insert((n, m));
        } else if let Some((a, rest)) = line.strip_prefix('A').and_then(number)
            && rest.starts_with(". ")
        {
            d.choices.insert(a);
        }
    }
    d
}

/// A citation found in a text: `§N`, `§N.M` or `AN`.
#[derive(Debug, PartialEq)]
enum Citation {
    Section(u32),
    Item(u32, u32),
    Choice(u32),
}

/// The citations in `text`. `A` counts only as a whole word (`A16`, not `AVX2`).
fn citations(text: &str) -> Vec<Citation> {
    let mut found = Vec::new();
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    for (k, &(at, c)) in chars.iter().enumerate() {
        let after = &text[at + c.len_utf8()..];
        if c == '§' {
            if let Some((n, rest)) = number(after) {
                match rest.strip_prefix('.').and_then(number) {
                    Some((m, _)) => found.push(Citation::Item(n, m)),
                    None => found.push(Citation::Section(n)),
                }
            }
        } else if c == 'A'
            && (k == 0 || !chars[k - 1].1.is_alphanumeric())
            && let Some((n, rest)) = number(after)
            && !rest.starts_with(|c: char| c.is_alphanumeric())
        {
            found.push(Citation::Choice(n));
        }
    }
    found
}

impl std::fmt::Display for Citation {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match *self {
            Citation::Section(n) => write!(f, "§{n}"),
            Citation::Item(n, m) => write!(f, "§{n}.{m}"),
            Citation::Choice(n) => write!(f, "A{n}"),
        }
    }
}

fn exists(d: &Defined, c: &Citation) -> bool {
    match *c {
        Citation::Section(n) => d.sections.contains(&n),
        Citation::Item(n, m) => d.items.contains(&(n, m)),
        Citation::Choice(n) => d.choices.contains(&n),
    }
}

#[test]
fn parser_finds_sections_items_and_choices() {
    let doc = "# T\n## 3. Decal map\n1. one\n2. two\n## 12. Choices\nA7. **x**\n";
    let d = defined(doc);
    assert_eq!(d.sections, BTreeSet::from([3, 12]));
    assert_eq!(d.items, BTreeSet::from([(3, 1), (3, 2)]));
    assert_eq!(d.choices, BTreeSet::from([7]));
    // Built at run time so that the workspace scan does not read these as citations.
    let cited = citations(&"(S3, S3.2, S7 step 5, A7, A1–A4; AVX2 and MA5 are not choices)".replace('S', "§"));
    assert_eq!(
        cited,
        [
            Citation::Section(3),
            Citation::Item(3, 2),
            Citation::Section(7),
            Citation::Choice(7),
            Citation::Choice(1),
            Citation::Choice(4)
        ]
    );
    let missing: Vec<_> = cited.iter().filter(|c| !exists(&d, c)).collect();
    assert_eq!(missing, [&Citation::Section(7), &Citation::Choice(1), &Citation::Choice(4)]);
}

#[test]
fn every_citation_of_the_method_resolves_inside_the_repository() {
    let root = workspace_root();
    let doc_path = root.join(DOC);
    let doc = std::fs::read_to_string(&doc_path)
        .unwrap_or_else(|e| panic!("{DOC} is missing ({e}): the method must be written down in the repository"));
    let d = defined(&doc);
    assert!(d.sections.len() >= 15 && d.choices.len() >= 31, "{DOC}: expected §0–§15 and A1–A31, found too few");

    let mut files = Vec::new();
    collect(&root, &mut files);
    let mut problems = Vec::new();
    let mut checked = 0;
    for path in &files {
        let Ok(text) = std::fs::read_to_string(path) else { continue };
        let shown = path.strip_prefix(&root).unwrap_or(path).display().to_string();
        let is_doc = *path == doc_path;
        for (number, line) in text.lines().enumerate() {
            if line.contains(OUTSIDE) {
                problems.push(format!("{shown}:{}: cites {OUTSIDE}, which is not in the repository", number + 1));
            }
            // Choices are only recognised where the line cites the method: all of it in the document itself, else
            // what follows the first mention of the document.
            let choices = if is_doc { Some(line) } else { line.find(DOC).map(|at| &line[at + DOC.len()..]) };
            let sections = citations(line).into_iter().filter(|c| !matches!(c, Citation::Choice(_)));
            let choices =
                choices.map(citations).unwrap_or_default().into_iter().filter(|c| matches!(c, Citation::Choice(_)));
            for c in sections.chain(choices) {
                checked += 1;
                if !exists(&d, &c) {
                    problems.push(format!("{shown}:{}: cites {c}, which {DOC} does not have", number + 1));
                }
            }
        }
    }
    assert!(checked >= 30, "only {checked} citations of {DOC} found under {}: wrong root?", root.display());
    assert!(problems.is_empty(), "{} bad citation(s):\n{}", problems.len(), problems.join("\n"));
}

//! The command line's spelling of the library's advice ([`patchrelax_usd::error::Advice`]): the library's messages
//! say what is wrong; the flags that fix it are added here.

use patchrelax_usd::error::{Advice, Error};

/// A library error as the command line prints it: the message, then the flags its advice names.
pub fn message(e: Error) -> String {
    spelled(e.to_string(), e.advice())
}

/// A library error's `text` followed by the flags of its `advice`.
pub fn spelled(text: String, advice: Option<Advice>) -> String {
    match advice.map(flags) {
        Some(flags) => format!("{text} (on the command line: {flags})"),
        None => text,
    }
}

/// The flags that follow each piece of advice.
fn flags(advice: Advice) -> &'static str {
    match advice {
        Advice::Replace => "give --force to replace it",
        Advice::NameMeshes => "--prim MESH",
        Advice::GiveRest => "--rest-prim PATH, or another rest: --rest-time, --rest-attr, --rest-current",
        Advice::NameRestAttr => "--rest-attr NAME",
        Advice::RestPerMesh => "--prim MESH --rest-prim REST for each mesh, in order",
        Advice::ChunkSize => "--chunk-frames N needs N of at least 1",
        Advice::Unchunked => "run without --chunk-frames",
        Advice::ClipFrames => "--clip needs --frames START:END",
        Advice::ChunkedAlone => "--chunk-frames cannot be combined with --frames, --clip or --keep-going",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advice_is_spelled_as_flags_after_the_library_message() {
        let e = Error::output(std::path::Path::new("o.clips"), "exists (from another run)").advised(Advice::Replace);
        assert_eq!(message(e), "o.clips: exists (from another run) (on the command line: give --force to replace it)");
        let e = Error::NothingToRelax { file: "in.usda".into(), found: "/a".into() };
        assert!(message(e).ends_with("meshes found: /a (on the command line: --prim MESH)"));
        assert_eq!(message(Error::Usage("plain".into())), "plain", "no advice, no flags");
    }
}

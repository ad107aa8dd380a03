//! The text (`.usda`) format, where openusd 0.6.0's text reader and writer differ from Pixar's:
//!
//! | file | concept |
//! |---|---|
//! | [`nesting`] | containment of crafted text: how deep it nests |
//! | [`strings`] | exact layer metadata strings through text layers |

pub mod nesting;
pub mod strings;

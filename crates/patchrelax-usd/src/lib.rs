//! USD stage processor.

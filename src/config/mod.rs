//! Versioned run configuration (TOML), presets, validation and `--set`.
//!
//! Every key has a default (see [`Config::default`]) and a one-line
//! description in [`KEY_DOCS`]; `bedload config PRESET` prints the whole
//! resolved file with those descriptions as comments. Unknown keys are
//! rejected. All quantities are SI.

mod docs;
mod format;
mod load;
mod overrides;
mod presets;
mod schema;
#[cfg(test)]
mod tests;
mod toml_out;
mod validate;

pub use docs::{doc_of, KEY_DOCS};
pub use format::{num, round_sig, toml_float};
pub use overrides::{apply_overrides, nearest_hint};
pub use presets::{PAPER_TABLE2, PRESETS};
pub use schema::*;
pub use validate::{FRACTION_TOLERANCE, MAX_CLASSES};
